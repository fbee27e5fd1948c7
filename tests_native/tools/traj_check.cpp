// traj_check FILE...: runs the firmware's own parser and checks on trajectory
// files, as the device would with its default limits. Prints per file the
// parse error or every violation, then "FILE: ok" / "FILE: unsafe N" /
// "FILE: syntax". Exit 0 if all ok, 1 if any unsafe or syntax, 2 on usage
// error or an unreadable file. --json prints one JSON object per file instead.
// Each JSON object also carries "reply": what the device answers for that
// file (its TrajSink, as for `run NAME smooth`: "" when accepted, else the
// parse error or "unsafe: N violations, first: ..."), so a test compares the
// host's words with the arm's own. Any number of files go through one process
// (a test's batch of thousands: no process per file).
// --config PERSEUS.CFG takes the arm geometry, link clearance and body box
// from a configuration file, as the device does at boot (a refused entry is a
// usage error here, so a test cannot run on a geometry it did not mean).
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <string>

#include "app_traj_sink.h"
#include "link_config.h"
#include "settings.h"
#include "settings_geometry.h"
#include "traj_check.h"
#include "traj_parse.h"

namespace {

Trajectory g_traj;   // 12 KB: static, as on the device
Trajectory g_sink_traj;   // the device's sink parses into its own
TrajLimits g_limits;

void usage() {
  fprintf(stderr,
          "usage: traj_check [--json] [--legacy-interval MS] [--chunk N] [--config PERSEUS.CFG] FILE...\n"
          "  checks PTRJ v1 and legacy trajectory files with the firmware's parser and default limits\n"
          "  (--config: the geometry, clearance and body box of that configuration file)\n");
}

// Reads the geometry keys of a PERSEUS.CFG into g_limits; false (and why on stderr) if any entry is refused.
bool load_config(const char* path) {
  FILE* f = fopen(path, "rb");
  if (!f) {
    fprintf(stderr, "traj_check: cannot read %s: %s\n", path, strerror(errno));
    return false;
  }
  static Settings s;
  SettingsParser p;
  p.begin(&s);
  char buf[256];
  size_t n;
  while ((n = fread(buf, 1, sizeof(buf), f)) > 0) p.feed(buf, n);
  fclose(f);
  p.finish();
  for (uint16_t i = 0; i < p.error_count(); ++i) {
    if (p.error(i).severity != SETTINGS_ERROR) continue;
    char line[160];
    p.describe(i, line, sizeof(line));
    fprintf(stderr, "traj_check: %s\n", line);
  }
  if (p.refused()) return false;
  settings_apply_geometry(s, &g_limits);
  return true;
}

// JSON string escaping for messages and names.
std::string json_str(const char* s) {
  std::string out = "\"";
  for (; *s; ++s) {
    const unsigned char c = (unsigned char)*s;
    if (c == '"' || c == '\\') {
      out += '\\';
      out += (char)c;
    } else if (c < 0x20 || c > 0x7E) {
      char buf[8];
      snprintf(buf, sizeof(buf), "\\u%04x", c);
      out += buf;
    } else {
      out += (char)c;
    }
  }
  return out + "\"";
}

// 0 ok, 1 syntax or unsafe, 2 unreadable.
int check_file(const char* path, bool json, uint32_t interval_ms, size_t chunk) {
  FILE* f = fopen(path, "rb");
  if (!f) {
    if (json) {
      printf("{\"file\": %s, \"verdict\": \"unreadable\", \"error\": %s}\n", json_str(path).c_str(),
             json_str(strerror(errno)).c_str());
    } else {
      printf("%s: cannot read: %s\n", path, strerror(errno));
    }
    return 2;
  }
  std::string data;
  char buf[4096];
  size_t n;
  while ((n = fread(buf, 1, sizeof(buf), f)) > 0) data.append(buf, n);
  fclose(f);
  // Small chunks, as SD blocks and WiFi packets arrive on the device.
  if (chunk == 0 || chunk > sizeof(buf)) chunk = sizeof(buf);
  TrajParser p;
  p.begin(&g_traj, interval_ms);
  bool ok = true;
  for (size_t at = 0; ok && at < data.size(); at += chunk) {
    ok = p.feed(data.data() + at, data.size() - at < chunk ? data.size() - at : chunk);
  }
  if (ok) ok = p.finish();
  // The device's answer: the bytes through its own sink, as `run NAME smooth` takes them.
  char reply[LINK_MAX_OUT_LINE] = {0};   // the room the device's upload and run verdicts have
  {
    TrajSink sink;
    sink.setup(&g_sink_traj, &g_limits, interval_ms, true);
    sink.begin();
    bool fed = true;
    for (size_t at = 0; fed && at < data.size(); at += chunk) {
      fed = sink.feed(data.data() + at, data.size() - at < chunk ? data.size() - at : chunk);
    }
    if (sink.finish(reply, sizeof reply)) reply[0] = '\0';
  }
  if (!ok) {
    if (json) {
      printf("{\"file\": %s, \"verdict\": \"syntax\", \"error\": {\"line\": %u, \"message\": %s}, \"reply\": %s}\n",
             json_str(path).c_str(), (unsigned)p.error().line, json_str(p.error().message).c_str(),
             json_str(reply).c_str());
    } else {
      printf("%s: %s\n%s: syntax\n", path, p.error().message, path);
    }
    return 1;
  }
  TrajReport report;
  const bool safe = traj_check(g_traj, g_limits, &report);
  if (json) {
    printf("{\"file\": %s, \"verdict\": \"%s\", \"legacy\": %s, \"waypoints\": %u, \"duration_ms\": %u, \"total\": %u, \"violations\": [",
           json_str(path).c_str(), safe ? "ok" : "unsafe", g_traj.legacy ? "true" : "false", (unsigned)g_traj.count,
           (unsigned)g_traj.wp[g_traj.count - 1].t_ms, (unsigned)report.total);
    for (uint16_t i = 0; i < report.stored; ++i) {
      const TrajViolation& v = report.v[i];
      char text[128];
      traj_describe(v, text, sizeof(text));
      printf("%s{\"kind\": \"%s\", \"channel\": %u, \"waypoint\": %u, \"sample\": %u, \"samples\": %u, \"value\": %d, \"limit\": %d, \"text\": %s}",
             i ? ", " : "", traj_violation_name(v.kind), (unsigned)v.channel, (unsigned)v.waypoint, (unsigned)v.sample,
             (unsigned)v.samples, (int)v.value, (int)v.limit, json_str(text).c_str());
    }
    printf("], \"reply\": %s}\n", json_str(reply).c_str());
  } else {
    for (uint16_t i = 0; i < report.stored; ++i) {
      char text[128];
      traj_describe(report.v[i], text, sizeof(text));
      printf("%s: %s\n", path, text);
    }
    if (report.total > report.stored) printf("%s: ... and %u more\n", path, (unsigned)(report.total - report.stored));
    if (safe) printf("%s: ok\n", path);
    else printf("%s: unsafe %u\n", path, (unsigned)report.total);
  }
  return safe ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  bool json = false;
  uint32_t interval = PERSEUS_LEGACY_INTERVAL_MS;
  size_t chunk = 64;
  int first = 1;
  traj_default_limits(&g_limits);
  for (; first < argc && argv[first][0] == '-' && argv[first][1] == '-'; ++first) {
    const std::string opt = argv[first];
    if (opt == "--") {
      ++first;
      break;
    } else if (opt == "--json") {
      json = true;
    } else if ((opt == "--legacy-interval" || opt == "--chunk") && first + 1 < argc) {
      char* end = nullptr;
      const unsigned long v = strtoul(argv[++first], &end, 10);
      if (*end != '\0' || v == 0 || v > 3600000ul) {
        fprintf(stderr, "traj_check: %s needs a number 1..3600000, got '%s'\n", opt.c_str(), argv[first]);
        return 2;
      }
      if (opt == "--chunk") chunk = v; else interval = (uint32_t)v;
    } else if (opt == "--config" && first + 1 < argc) {
      if (!load_config(argv[++first])) return 2;
    } else if (opt == "--help") {
      usage();
      return 0;
    } else {
      fprintf(stderr, "traj_check: unknown option '%s'\n", opt.c_str());
      usage();
      return 2;
    }
  }
  if (first >= argc) {
    usage();
    return 2;
  }
  int worst = 0;
  for (int i = first; i < argc; ++i) {
    const int r = check_file(argv[i], json, interval, chunk);
    if (r > worst) worst = r;
  }
  return worst;
}
