// The command table (link_command_table.h) against what the link and the
// user's reference say: docs/host-link.md's command list names exactly the
// table's commands with the table's access rule, `help`'s footer names the
// CONTROLLER commands, and every command's words are the table's.
#include <gtest/gtest.h>

#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "link_command.h"

namespace {

using namespace hostlink;

std::string read_doc() {
  std::ifstream f(std::string(PERSEUS_SOURCE_DIR) + "/docs/host-link.md");
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

std::vector<std::string> split_cells(const std::string& row) {
  std::vector<std::string> cells;
  std::string cur;
  for (size_t i = 1; i < row.size(); ++i) {  // row[0] is the leading '|'
    if (row[i] == '\\' && i + 1 < row.size() && row[i + 1] == '|') {
      cur += '|';
      ++i;
    } else if (row[i] == '|') {
      size_t a = cur.find_first_not_of(' '), b = cur.find_last_not_of(' ');
      cells.push_back(a == std::string::npos ? "" : cur.substr(a, b - a + 1));
      cur.clear();
    } else {
      cur += row[i];
    }
  }
  return cells;
}

// The `...` spans of a cell.
std::vector<std::string> code_spans(const std::string& cell) {
  std::vector<std::string> out;
  size_t p = 0;
  while ((p = cell.find('`', p)) != std::string::npos) {
    size_t q = cell.find('`', p + 1);
    if (q == std::string::npos) break;
    out.push_back(cell.substr(p + 1, q - p - 1));
    p = q + 1;
  }
  return out;
}

struct DocRow {
  std::vector<std::string> syntax;  // each `...` of the first cell
  std::string tcp;                  // the third cell
};

// The rows of the table under "## Commands", by command word.
std::vector<DocRow> doc_commands() {
  std::string doc = read_doc();
  size_t a = doc.find("\n## Commands\n");
  EXPECT_NE(a, std::string::npos) << "docs/host-link.md has no '## Commands' section";
  size_t b = doc.find("\n#", a + 1);
  std::istringstream in(doc.substr(a, b - a));
  std::vector<DocRow> rows;
  std::string line;
  while (std::getline(in, line)) {
    if (line.compare(0, 3, "| `") != 0) continue;
    std::vector<std::string> cells = split_cells(line);
    if (cells.size() < 3) continue;
    DocRow r;
    r.syntax = code_spans(cells[0]);
    r.tcp = cells[2];
    rows.push_back(r);
  }
  return rows;
}

std::string first_word(const std::string& s) { return s.substr(0, s.find(' ')); }

// A help line's command column: the text before its first run of two spaces.
std::string help_syntax(const char* line) {
  std::string s(line);
  return s.substr(0, s.find("  "));
}

TEST(CommandTable, VerbsAreTheTableInOrderAndWordsAreUnique) {
  std::set<std::string> words;
  for (size_t i = 0; i < COMMAND_COUNT; ++i) {
    const CommandSpec& c = COMMAND_SPECS[i];
    EXPECT_EQ((size_t)c.verb, i + 1) << c.word;
    EXPECT_EQ(command_spec(c.verb), &c) << c.word;
    EXPECT_TRUE(words.insert(c.word).second) << c.word << " declared twice";
    EXPECT_EQ(std::string(verb_word(c.verb)), c.word);
    EXPECT_EQ(verb_changes_state(c.verb), c.access == Access::CONTROLLER) << c.word;
    EXPECT_EQ(first_word(c.help), c.word) << "help line of " << c.word << ": " << c.help;
    if (c.owner == Owner::HUB) {
      EXPECT_TRUE(c.during_run) << c.word << ": only the app can refuse during a run";
    }
  }
  EXPECT_EQ(command_spec(Verb::NONE), nullptr);
}

TEST(CommandTable, EveryCommandParsesToItsVerb) {
  // one well-formed line per argument pattern
  const char* sample[] = {"", "", " WAVE", "", " WAVE step", " on", " 57600", " WAVE 10 0a0b0c0d", ""};
  for (size_t i = 0; i < COMMAND_COUNT; ++i) {
    const CommandSpec& spec = COMMAND_SPECS[i];
    std::string line = std::string(spec.word) + sample[(size_t)spec.args];
    Command c;
    char err[LINK_MAX_OUT_LINE];
    ASSERT_TRUE(parse_command(line.c_str(), c, err, sizeof err)) << line << ": " << err;
    EXPECT_EQ(c.verb, spec.verb) << line;
  }
}

TEST(CommandTable, DocsListExactlyTheTableWithItsAccessRule) {
  std::vector<DocRow> rows = doc_commands();
  ASSERT_FALSE(rows.empty()) << "no command rows under '## Commands' in docs/host-link.md";
  std::set<std::string> documented;
  for (const DocRow& r : rows) {
    ASSERT_FALSE(r.syntax.empty());
    std::string word = first_word(r.syntax[0]);
    documented.insert(word);
    const CommandSpec* spec = nullptr;
    for (size_t i = 0; i < COMMAND_COUNT; ++i)
      if (word == COMMAND_SPECS[i].word) spec = &COMMAND_SPECS[i];
    ASSERT_NE(spec, nullptr) << "docs/host-link.md lists '" << word << "', which the command table lacks";
    bool says_yes = r.tcp.compare(0, 3, "yes") == 0;
    EXPECT_EQ(says_yes, spec->access == Access::CONTROLLER)
        << word << ": the docs say '" << r.tcp << "' about auth+control over TCP";
  }
  for (size_t i = 0; i < COMMAND_COUNT; ++i) {
    const CommandSpec& c = COMMAND_SPECS[i];
    EXPECT_TRUE(documented.count(c.word)) << "docs/host-link.md's command list lacks " << c.word;
    // each help line's syntax is one the docs show
    for (const char* h : {c.help, c.help2}) {
      if (h == nullptr || h[0] == ' ') continue;
      std::string syn = help_syntax(h);
      bool found = false;
      for (const DocRow& r : rows)
        for (const std::string& s : r.syntax) found = found || s == syn;
      EXPECT_TRUE(found) << "docs/host-link.md shows no `" << syn << "` (help: " << h << ")";
    }
  }
}

TEST(CommandTable, HelpFooterNamesTheControllerCommands) {
#define FOOTER_TEXT(text) text "\n"
  std::string footer = LINK_HELP_FOOTER(FOOTER_TEXT);
#undef FOOTER_TEXT
  footer = footer.substr(0, footer.find('\n'));
  size_t p = footer.find("Over TCP, ");
  ASSERT_NE(p, std::string::npos);
  std::istringstream in(footer.substr(p + 10));
  std::set<std::string> named, controller;
  std::string w;
  while (in >> w) named.insert(w);
  for (size_t i = 0; i < COMMAND_COUNT; ++i)
    if (COMMAND_SPECS[i].access == Access::CONTROLLER) controller.insert(COMMAND_SPECS[i].word);
  EXPECT_EQ(named, controller);
}

}  // namespace
