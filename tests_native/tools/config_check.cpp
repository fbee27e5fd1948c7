// config_check FILE...: runs the firmware's own configuration parser
// (firmware/lib/settings) on PERSEUS.CFG files, as the device does at boot.
// Runs on the PC: `perseus config check` and the host/device agreement test
// use it for the device's verdict. Prints, per file, every report as the
// device words it, then "FILE: ok" or "FILE: refused N" (N entries refused,
// each keeps its default). --json prints one JSON object per file instead:
// {"file", "refused", "reports": [{"line", "severity", "key", "text"}]}.
// Exit 0 if no entry of any file was refused, 1 if any was, 2 on usage error
// or an unreadable file.
#include <errno.h>
#include <stdio.h>
#include <string.h>
#include <string>

#include "settings.h"

namespace {

Settings g_settings;  // static, as on the device

std::string json_str(const char* s) {
  std::string out = "\"";
  for (; *s; ++s) {
    unsigned char c = static_cast<unsigned char>(*s);
    if (c == '"' || c == '\\') {
      out += '\\';
      out += static_cast<char>(c);
    } else if (c < 0x20) {
      char esc[8];
      snprintf(esc, sizeof(esc), "\\u%04x", c);
      out += esc;
    } else {
      out += static_cast<char>(c);
    }
  }
  return out + "\"";
}

// 0 no entry refused, 1 some refused, 2 unreadable.
int check_file(const char* path, bool json) {
  FILE* f = fopen(path, "rb");
  if (!f) {
    fprintf(stderr, "config_check: cannot read %s: %s\n", path, strerror(errno));
    return 2;
  }
  SettingsParser p;
  p.begin(&g_settings);
  char buf[256];
  size_t n;
  while ((n = fread(buf, 1, sizeof(buf), f)) > 0) p.feed(buf, n);
  fclose(f);
  p.finish();
  std::string reports;
  for (uint16_t i = 0; i < p.error_count(); ++i) {
    const SettingsError& e = p.error(i);
    char line[200];
    p.describe(i, line, sizeof(line));
    if (json) {
      char head[64];
      snprintf(head, sizeof(head), "%s{\"line\": %u, \"severity\": \"%s\", \"key\": ", i ? ", " : "",
               static_cast<unsigned>(e.line), e.severity == SETTINGS_ERROR ? "error" : "note");
      reports += head;
      reports += json_str(e.key) + ", \"text\": " + json_str(line) + "}";
    } else {
      printf("%s: %s\n", path, line);
    }
  }
  unsigned refused = static_cast<unsigned>(p.refused());
  if (json) {
    printf("{\"file\": %s, \"refused\": %u, \"reports\": [%s]}\n", json_str(path).c_str(), refused,
           reports.c_str());
  } else if (refused) {
    printf("%s: refused %u\n", path, refused);
  } else {
    printf("%s: ok\n", path);
  }
  return refused ? 1 : 0;
}

}  // namespace

int main(int argc, char** argv) {
  bool json = false;
  int first = 1;
  if (argc > 1 && strcmp(argv[1], "--json") == 0) {
    json = true;
    first = 2;
  }
  if (first >= argc || argv[first][0] == '-') {
    fprintf(stderr, "usage: config_check [--json] PERSEUS.CFG...\n"
                    "  judges configuration files with the firmware's own parser\n");
    return 2;
  }
  int worst = 0;
  for (int i = first; i < argc; ++i) {
    int rc = check_file(argv[i], json);
    if (rc > worst) worst = rc;
  }
  return worst;
}
