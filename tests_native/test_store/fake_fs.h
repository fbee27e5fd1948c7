// An in-memory card for the store tests: the same rules as the SD card
// (upper-case 8.3 paths, one writer at a time), plus fault injection: fail a
// chosen mutating operation, or cut the power at one (that operation and
// every later one lost, optionally a torn write or the loss of everything not
// yet synced), then power_cycle() and mount a fresh store on what is left.
#ifndef FAKE_FS_H
#define FAKE_FS_H

#include <string.h>
#include <map>
#include <set>
#include <string>
#include <vector>
#include "store_fs.h"
#include "store_name.h"

class FakeFs : public FileSystem {
 public:
  enum CutMode { CUT_CLEAN, CUT_TORN, CUT_LOSE_UNSYNCED };
  enum FailMode { FAIL_ERROR, FAIL_SHORT };

  std::map<std::string, std::vector<uint8_t> > files;
  std::map<std::string, std::vector<uint8_t> > durable;  // as last synced
  std::set<std::string> dirs;
  long ops = 0;           // mutating operations so far
  long cut_at = -1;       // power lost at this operation
  CutMode cut_mode = CUT_CLEAN;
  bool dead = false;
  long fail_at = -1;      // this mutating operation fails (once)
  FailMode fail_mode = FAIL_ERROR;
  long reads = 0;         // read calls so far
  long fail_read_at = -1; // this read call fails
  long short_read_at = -1; // this read call returns one byte less than asked (as a card may)
  bool size_fails = false; // size() answers -1 (the card cannot tell)
  bool refuse_mkdir = false;
  size_t capacity = static_cast<size_t>(-1);  // bytes the card holds: writes past it are cut short (a full card)
  bool read_only = false;                     // write-protected: nothing can be created, written or removed
  std::vector<uint32_t> write_sizes;  // len of every successful write call

  // every field of every handle: a FakeFs is copied (power-loss tests), and a
  // copied uninitialised bool is undefined behaviour (UBSan in make test-asan)
  FakeFs() { for (int i = 0; i < 8; ++i) h_[i] = Handle{false, false, std::string(), 0}; }

  // Power comes back: handles gone, unsynced data lost if the cut mode says so.
  void power_cycle() {
    if (dead && cut_mode == CUT_LOSE_UNSYNCED) files = durable;
    for (int i = 0; i < 8; ++i) h_[i] = Handle{false, false, std::string(), 0};
    dead = false;
    cut_at = -1;
    fail_at = -1;
  }

  std::string text(const std::string& path) const {
    std::map<std::string, std::vector<uint8_t> >::const_iterator it = files.find(path);
    return it == files.end() ? std::string() : std::string(it->second.begin(), it->second.end());
  }
  void put(const std::string& path, const std::string& data) {
    files[path].assign(data.begin(), data.end());
    durable[path] = files[path];
  }
  std::vector<std::string> in_dir(const std::string& dir) const {
    std::vector<std::string> out;
    for (std::map<std::string, std::vector<uint8_t> >::const_iterator it = files.begin(); it != files.end(); ++it) {
      if (parent(it->first) == dir) out.push_back(it->first);
    }
    return out;
  }

  int open_read(const char* path) {
    if (dead || !store_path_valid(path) || !files.count(path)) return -1;
    int h = slot();
    if (h < 0) return -1;
    h_[h] = Handle{true, false, path, 0};
    return h;
  }
  int open_new(const char* path) { return open_writer(path, true); }
  int open_append(const char* path) { return open_writer(path, false); }
  int32_t read(int h, uint8_t* buf, uint32_t len) {
    if (dead || !valid(h) || h_[h].writer) return -1;
    if (reads == short_read_at && len > 1) --len;
    if (reads++ == fail_read_at) return -1;
    const std::vector<uint8_t>& d = files[h_[h].path];
    uint32_t n = 0;
    while (n < len && h_[h].pos < d.size()) buf[n++] = d[h_[h].pos++];
    return static_cast<int32_t>(n);
  }
  int32_t write(int h, const uint8_t* buf, uint32_t len) {
    if (!valid(h) || !h_[h].writer) return -1;
    int f = mutate();
    std::vector<uint8_t>& d = files[h_[h].path];
    if (f == CUT_NOW) {
      if (cut_mode == CUT_TORN) d.insert(d.end(), buf, buf + len / 2);
      return -1;
    }
    if (f == FAIL_NOW) {
      if (fail_mode == FAIL_SHORT) {
        d.insert(d.end(), buf, buf + len / 2);
        return static_cast<int32_t>(len / 2);
      }
      return -1;
    }
    if (f != GO) return -1;
    size_t used = 0;
    for (std::map<std::string, std::vector<uint8_t> >::const_iterator it = files.begin(); it != files.end(); ++it)
      used += it->second.size();
    if (used + len > capacity) len = static_cast<uint32_t>(capacity > used ? capacity - used : 0);
    d.insert(d.end(), buf, buf + len);
    write_sizes.push_back(len);
    return static_cast<int32_t>(len);
  }
  bool seek(int h, uint32_t pos) {
    if (dead || !valid(h) || pos > files[h_[h].path].size()) return false;
    h_[h].pos = pos;
    return true;
  }
  int32_t size(int h) {
    if (dead || !valid(h) || size_fails) return -1;
    return static_cast<int32_t>(files[h_[h].path].size());
  }
  bool sync(int h) {
    if (!valid(h)) return false;
    if (!h_[h].writer) return !dead;
    if (mutate() != GO) return false;
    durable[h_[h].path] = files[h_[h].path];
    return true;
  }
  bool close(int h) {
    if (!valid(h)) return false;
    bool ok = true;
    if (h_[h].writer) ok = sync(h);
    h_[h].used = false;
    return ok && !dead;
  }
  bool remove(const char* path) {
    if (dead || read_only || !store_path_valid(path) || !files.count(path) || open_count(path)) return false;
    if (mutate() != GO) return false;
    files.erase(path);
    durable.erase(path);
    return true;
  }
  bool exists(const char* path) {
    if (dead || !store_path_valid(path)) return false;
    return files.count(path) || dirs.count(path);
  }
  bool make_dir(const char* path) {
    if (dead || refuse_mkdir || read_only || !store_path_valid(path) || dirs.count(path) || files.count(path)) return false;
    if (mutate() != GO) return false;
    dirs.insert(path);
    return true;
  }
  bool list(const char* dir, uint16_t index, char* name, uint32_t cap, uint32_t* size) {
    if (dead) return false;
    std::vector<std::string> v = in_dir(dir);
    if (index >= v.size()) return false;
    std::string base = v[index].substr(v[index].rfind('/') == std::string::npos ? 0 : v[index].rfind('/') + 1);
    if (base.size() + 1 > cap) return false;
    memcpy(name, base.c_str(), base.size() + 1);
    if (size) *size = static_cast<uint32_t>(files[v[index]].size());
    return true;
  }

 private:
  struct Handle {
    bool used;
    bool writer;
    std::string path;
    size_t pos;
  };
  enum { GO, CUT_NOW, FAIL_NOW, DEAD };
  Handle h_[8];

  static std::string parent(const std::string& p) {
    size_t s = p.rfind('/');
    return s == std::string::npos ? std::string() : p.substr(0, s);
  }
  bool valid(int h) const { return h >= 0 && h < 8 && h_[h].used; }
  int slot() const {
    for (int i = 0; i < 8; ++i) if (!h_[i].used) return i;
    return -1;
  }
  int open_count(const std::string& path) const {
    int n = 0;
    for (int i = 0; i < 8; ++i) n += h_[i].used && h_[i].path == path;
    return n;
  }
  // Counts a mutating operation and decides its fate.
  int mutate() {
    if (dead) return DEAD;
    long op = ops++;
    if (op == cut_at) {
      dead = true;
      return CUT_NOW;
    }
    if (op == fail_at) return FAIL_NOW;
    return GO;
  }
  int open_writer(const char* path, bool truncate) {
    if (dead || read_only || !store_path_valid(path)) return -1;
    std::string p(path);
    std::string dir = parent(p);
    if (!dir.empty() && !dirs.count(dir)) return -1;
    for (int i = 0; i < 8; ++i) if (h_[i].used && h_[i].writer) return -1;  // SD: one writer
    int h = slot();
    if (h < 0) return -1;
    if (mutate() != GO) return -1;
    if (truncate || !files.count(p)) {
      files[p].clear();
      durable[p] = files[p];  // creation/truncation reaches the directory at once
    }
    h_[h] = Handle{true, true, p, 0};
    return h;
  }
};

#endif
