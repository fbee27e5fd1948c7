// perseus_config.h is the one place for tunables: each compile-time constant
// a firmware source defines is either defined there or named in its index
// under the file that defines it, and every name the index gives is where
// it says. A tunable added anywhere else fails here until it is indexed.
#include <dirent.h>
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <fstream>
#include <map>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <vector>

namespace {

const std::string kRoot = PERSEUS_SOURCE_DIR;

std::string read(const std::string& path) {
  std::ifstream f(path);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

void sources_under(const std::string& dir, std::vector<std::string>* out) {
  DIR* d = opendir((kRoot + "/" + dir).c_str());
  if (!d) return;
  while (dirent* e = readdir(d)) {
    std::string n = e->d_name;
    if (n == "." || n == "..") continue;
    std::string rel = dir + "/" + n;
    struct stat st;
    if (stat((kRoot + "/" + rel).c_str(), &st) != 0) continue;
    if (S_ISDIR(st.st_mode)) {
      sources_under(rel, out);
    } else if (n.size() > 2 && (n.substr(n.size() - 2) == ".h" || n.substr(n.size() - 4) == ".cpp")) {
      out->push_back(rel);
    }
  }
  closedir(d);
}

// Object-like macros a file defines and does not #undef again (local helpers
// of an X-macro expansion are undefined after use); include guards left out.
std::set<std::string> defines_of(const std::string& text) {
  std::set<std::string> defined, undefined;
  std::regex def(R"(^[ \t]*#[ \t]*define[ \t]+([A-Za-z_][A-Za-z0-9_]*)([ \t(]|$))");
  std::regex undef(R"(^[ \t]*#[ \t]*undef[ \t]+([A-Za-z_][A-Za-z0-9_]*))");
  std::istringstream in(text);
  std::string line;
  std::smatch m;
  while (std::getline(in, line)) {
    if (std::regex_search(line, m, def)) {
      if (m[2] == "(") continue;  // function-like
      std::string name = m[1];
      if (name.size() > 2 && name.compare(name.size() - 2, 2, "_H") == 0) continue;
      defined.insert(name);
    } else if (std::regex_search(line, m, undef)) {
      undefined.insert(m[1]);
    }
  }
  std::set<std::string> out;
  for (const std::string& n : defined)
    if (!undefined.count(n)) out.insert(n);
  return out;
}

// The index at the end of perseus_config.h: name -> the file it names.
std::map<std::string, std::string> index_of(const std::string& config) {
  std::map<std::string, std::string> where;
  size_t at = config.find("// --- the index:");
  EXPECT_NE(at, std::string::npos) << "perseus_config.h has no index";
  std::istringstream in(config.substr(at));
  std::string line, file;
  std::regex entry(R"(^// (firmware/[A-Za-z0-9_/]+\.(h|cpp)):(.*)$)");
  std::regex name(R"(\b[A-Z][A-Z0-9]*_[A-Z0-9_]+\b)");
  std::smatch m;
  while (std::getline(in, line)) {
    std::string rest = line;
    if (std::regex_match(line, m, entry)) {
      file = m[1];
      rest = m[3];
    } else if (line.compare(0, 5, "//   ") != 0) {
      continue;
    }
    // "...; perseus_version.cpp:" moves the rest of the entry to a file beside it
    size_t semi = rest.find("; ");
    size_t colon = rest.rfind(':');
    if (semi != std::string::npos && colon != std::string::npos && colon > semi) {
      std::string head = rest.substr(0, semi);
      for (std::sregex_iterator i(head.begin(), head.end(), name), e; i != e; ++i) where[i->str()] = file;
      std::string other = rest.substr(semi + 2, colon - semi - 2);
      file = file.substr(0, file.rfind('/') + 1) + other;
      rest = rest.substr(colon + 1);
    }
    for (std::sregex_iterator i(rest.begin(), rest.end(), name), e; i != e; ++i) where[i->str()] = file;
  }
  return where;
}

TEST(Common, ConfigIndexNamesEveryTunable) {
  const std::string config_path = "firmware/lib/common/perseus_config.h";
  std::string config = read(kRoot + "/" + config_path);
  std::set<std::string> in_config = defines_of(config);
  std::map<std::string, std::string> index = index_of(config);
  ASSERT_GT(index.size(), 100u) << "the index lists the tunables of every library and board";

  std::vector<std::string> files;
  sources_under("firmware/lib", &files);
  sources_under("firmware/src", &files);
  ASSERT_GT(files.size(), 50u);
  std::set<std::string> seen;
  for (const std::string& f : files) {
    if (f == config_path) continue;
    for (const std::string& n : defines_of(read(kRoot + "/" + f))) {
      seen.insert(n);
      if (in_config.count(n)) continue;
      auto it = index.find(n);
      if (it == index.end()) {
        ADD_FAILURE() << f << " defines " << n << ", which perseus_config.h's index does not name";
      } else {
        EXPECT_EQ(it->second, f) << n << ": the index says it lives in " << it->second;
      }
    }
  }
  for (const auto& e : index)
    EXPECT_TRUE(seen.count(e.first)) << "the index names " << e.first << " under " << e.second
                                     << ", which no firmware file defines";
}

}  // namespace
