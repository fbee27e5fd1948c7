// run_check smooth|step [--torque-check require|warn] FILE...: judges
// trajectory files exactly as the device does when asked `run NAME smooth` or
// `run NAME step`: the bytes go through the App's own TrajSink (parse, then
// every check, with the rules the mode applies) with the default limits, and
// a smooth run needs the file's torque verdict ok (torque_refusal) unless
// --torque-check warn (the configuration key; default require). Prints "FILE: accepted" or
// "FILE: refused: <the device's error text>". Exit 0 if all were accepted,
// 1 if any was refused, 2 on a usage error or an unreadable file.
#include <errno.h>
#include <stdio.h>
#include <string.h>

#include "app_traj_sink.h"
#include "traj_check.h"
#include "traj_torque.h"

namespace {

Trajectory g_traj;   // static, as on the device

// 0 accepted, 1 refused, 2 unreadable.
int judge(const char* path, bool smooth, bool torque_warn) {
  FILE* f = fopen(path, "rb");
  if (!f) {
    printf("%s: cannot read: %s\n", path, strerror(errno));
    return 2;
  }
  TrajLimits limits;
  traj_default_limits(&limits);
  TrajSink sink;
  // as App::cmd_run: a legacy file is held to speed and acceleration only for a smooth run
  sink.setup(&g_traj, &limits, PERSEUS_LEGACY_INTERVAL_MS, smooth);
  sink.begin();
  char buf[64];   // small chunks, as SD blocks arrive
  bool ok = true;
  size_t n;
  while (ok && (n = fread(buf, 1, sizeof buf, f)) > 0) ok = sink.feed(buf, n);
  fclose(f);
  char err[160] = {0};
  if (ok) ok = sink.finish(err, sizeof err);
  else sink.finish(err, sizeof err);
  // as App::torque_allows, after the file's own checks
  if (ok && smooth && !torque_warn) ok = !torque_refusal(g_traj.torque, path, err, sizeof err);
  if (ok) printf("%s: accepted\n", path);
  else printf("%s: refused: %s\n", path, err);
  return ok ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 3 || (strcmp(argv[1], "smooth") != 0 && strcmp(argv[1], "step") != 0)) {
    fprintf(stderr, "usage: run_check smooth|step [--torque-check require|warn] FILE...\n");
    return 2;
  }
  const bool smooth = strcmp(argv[1], "smooth") == 0;
  bool warn = false;
  int first = 2;
  if (strcmp(argv[2], "--torque-check") == 0) {
    if (argc < 5 || (strcmp(argv[3], "require") != 0 && strcmp(argv[3], "warn") != 0)) {
      fprintf(stderr, "run_check: --torque-check takes require or warn, then FILE...\n");
      return 2;
    }
    warn = strcmp(argv[3], "warn") == 0;
    first = 4;
  }
  int worst = 0;
  for (int i = first; i < argc; ++i) {
    const int r = judge(argv[i], smooth, warn);
    if (r > worst) worst = r;
  }
  return worst;
}
