#!/usr/bin/env python3
"""Builds the Arduino Due image (ELF + BIN) with Debian's arm-none-eabi toolchain.

  scripts/due_build.py [--out build/due] [--jobs N] [--locate]

Runs on the developer's PC (`make due`). The flags are those of platformio.ini's
[env:due] on top of the SAM core's own recipe (platform.txt): -O2 instead of -Os,
link-time optimisation with fat objects, gnu++11, no exceptions or RTTI. The
sources are the Arduino SAM core 1.6.12, WiFi 1.2.7 and SD 1.3.0, found (first
that answers, each checked for its version):
  1. ARDUINO_SAM_DIR, ARDUINO_WIFI_DIR, ARDUINO_SD_DIR (checkouts);
  2. PlatformIO: ~/.platformio/packages/framework-arduino-sam, the project's
     .pio/libdeps/due/{WiFi,SD} or ~/.platformio/lib/{WiFi,SD}*;
  3. Arduino15: ~/.arduino15/packages/arduino/hardware/sam/1.6.12 and
     ~/Arduino/libraries/{WiFi,SD}.
Nothing is copied into the repository: objects go to --out (build/due).
The build is a generated ninja file, so a second run rebuilds only what changed.

It prints flash and static RAM (.data + .bss) and fails above the 48 KB static
RAM budget (docs/building.md, "Static RAM budget").

Exit status: 0 built and within budget; 2 bad argument; 3 the SAM core, WiFi or
SD sources are not found or not the pinned version (the message says what to
install); 4 the arm-none-eabi toolchain or ninja is missing; 5 the build failed;
6 static RAM above the budget. `--locate` prints the three source folders
(exit 0) or why not (exit 3) and builds nothing.
"""
import argparse
import glob
import os
import re
import shlex
import shutil
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
STATIC_RAM_MAX = 49152  # 48 KB: half the SAM3X8E's RAM, the rest for the stacks
FLASH_MAX = 524288

EXIT_USAGE, EXIT_NO_SOURCES, EXIT_NO_TOOLS, EXIT_BUILD, EXIT_OVER_BUDGET = 2, 3, 4, 5, 6

SAM_VERSION, WIFI_VERSION, SD_VERSION = "1.6.12", "1.2.7", "1.3.0"

# How to get each one, in the words of docs/building.md section 1.
INSTALL_HINT = (
    "  get them in one of these ways:\n"
    "    checkouts:   git clone -b 1.6.12 https://github.com/arduino/ArduinoCore-sam  -> ARDUINO_SAM_DIR\n"
    "                 git clone -b 1.2.7 https://github.com/arduino-libraries/WiFi   -> ARDUINO_WIFI_DIR\n"
    "                 git clone -b 1.3.0 https://github.com/arduino-libraries/SD     -> ARDUINO_SD_DIR\n"
    "    PlatformIO:  pio pkg install -e due   (platformio.ini pins them)\n"
    "    arduino-cli: arduino-cli core install arduino:sam@1.6.12 && "
    "arduino-cli lib install SD@1.3.0 WiFi@1.2.7")


class SourcesMissing(Exception):
    """A source tree the image needs is not on the machine (or is another version)."""


def _properties(path):
    out = {}
    try:
        with open(path, encoding="utf-8", errors="replace") as f:
            for line in f:
                if "=" in line and not line.lstrip().startswith("#"):
                    k, v = line.split("=", 1)
                    out[k.strip()] = v.strip()
    except OSError:
        pass
    return out


def sam_version(d):
    """The SAM core's version: platform.txt (a checkout, Arduino15) or package.json (PlatformIO)."""
    v = _properties(os.path.join(d, "platform.txt")).get("version")
    if v:
        return v
    try:
        with open(os.path.join(d, "package.json"), encoding="utf-8") as f:
            m = re.search(r'"version"\s*:\s*"([^"]+)"', f.read())
    except OSError:
        m = None
    if not m:
        return None
    # PlatformIO numbers the core 1.10612.x for 1.6.12
    pm = re.match(r"^(\d+)\.1(\d\d)(\d\d)\.", m.group(1))
    return "%d.%d.%d" % (int(pm.group(1)), int(pm.group(2)), int(pm.group(3))) if pm else m.group(1)


def lib_version(d):
    v = _properties(os.path.join(d, "library.properties")).get("version")
    if v:
        return v
    try:
        with open(os.path.join(d, "library.json"), encoding="utf-8") as f:
            m = re.search(r'"version"\s*:\s*"([^"]+)"', f.read())
        return m.group(1) if m else None
    except OSError:
        return None


def _home():
    return os.path.expanduser("~")


def _candidates(env, name):
    """Folders to try for one of the three, in order, as (where, path)."""
    home = _home()
    if name == "sam":
        if env.get("ARDUINO_SAM_DIR"):
            return [("ARDUINO_SAM_DIR", env["ARDUINO_SAM_DIR"])]
        return [("PlatformIO", os.path.join(home, ".platformio/packages/framework-arduino-sam")),
                ("Arduino15", os.path.join(home, ".arduino15/packages/arduino/hardware/sam", SAM_VERSION))]
    var = {"wifi": "ARDUINO_WIFI_DIR", "sd": "ARDUINO_SD_DIR"}[name]
    if env.get(var):
        return [(var, env[var])]
    lib = {"wifi": "WiFi", "sd": "SD"}[name]
    out = [("PlatformIO", os.path.join(ROOT, ".pio/libdeps/due", lib))]
    out += [("PlatformIO", p) for p in sorted(glob.glob(os.path.join(home, ".platformio/lib", lib + "*")))]
    out.append(("Arduino15", os.path.join(home, "Arduino/libraries", lib)))
    return out


def locate(env=None):
    """The three source folders {sam, wifi, sd}; SourcesMissing names every one not found."""
    env = os.environ if env is None else env
    want = {"sam": (SAM_VERSION, sam_version, "cores/arduino/Arduino.h", "Arduino SAM core"),
            "wifi": (WIFI_VERSION, lib_version, "src/WiFi.h", "WiFi library"),
            "sd": (SD_VERSION, lib_version, "src/SD.h", "SD library")}
    found, problems = {}, []
    for name, (version, get_version, marker, label) in want.items():
        tried = []
        for where, path in _candidates(env, name):
            if not os.path.isfile(os.path.join(path, marker)):
                tried.append("%s %s: no %s" % (where, path, marker))
                continue
            v = get_version(path)
            if v != version:
                tried.append("%s %s: version %s, not %s" % (where, path, v, version))
                continue
            found[name] = path
            break
        else:
            problems.append("%s %s not found (%s)" % (label, version, "; ".join(tried)))
    if problems:
        raise SourcesMissing("\n".join(problems))
    return found


def _ninja_escape(s):
    return s.replace("$", "$$").replace(" ", "$ ").replace(":", "$:")


def _sources(sam, wifi, sd):
    """(group, source) of every file the image compiles; group 'app' is linked as objects,
    the others go into one archive each, as PlatformIO builds the framework and libraries."""
    core = os.path.join(sam, "cores/arduino")
    groups = {
        "core": sorted(glob.glob(os.path.join(core, "*.c")) + glob.glob(os.path.join(core, "*.cpp"))
                       + glob.glob(os.path.join(core, "*.S")) + glob.glob(os.path.join(core, "USB/*.cpp"))
                       + glob.glob(os.path.join(core, "avr/*.c"))
                       + [os.path.join(sam, "variants/arduino_due_x/variant.cpp")]),
        "SPI": [os.path.join(sam, "libraries/SPI/src/SPI.cpp")],
        "WiFi": sorted(glob.glob(os.path.join(wifi, "src/*.cpp")) + glob.glob(os.path.join(wifi, "src/utility/*.cpp"))),
        "SD": sorted(glob.glob(os.path.join(sd, "src/*.cpp")) + glob.glob(os.path.join(sd, "src/utility/*.cpp"))),
    }
    app = sorted(glob.glob(os.path.join(ROOT, "firmware/src/due/*.cpp")))
    for d in sorted(glob.glob(os.path.join(ROOT, "firmware/lib/*/"))):
        app += sorted(glob.glob(os.path.join(d, "*.cpp")))
    groups["app"] = app
    return groups


def flags(sam, wifi, sd, out):
    """Compiler and linker flags: the core's platform.txt recipe for arduino_due_x_dbg, with
    platformio.ini's [env] and [env:due] build_flags on top (later -O wins)."""
    variant = os.path.join(sam, "variants/arduino_due_x")
    cpu = ["-mcpu=cortex-m3", "-mthumb"]
    defines = ["-DF_CPU=84000000L", "-DARDUINO=10812", "-DARDUINO_SAM_DUE", "-DARDUINO_ARCH_SAM",
               "-D__SAM3X8E__", "-DUSB_VID=0x2341", "-DUSB_PID=0x003e", "-DUSBCON",
               "-DUSB_MANUFACTURER=\"Arduino LLC\"", "-DUSB_PRODUCT=\"Arduino Due\"",
               "-DPERSEUS_HAVE_BUILD_VERSION_H"]
    includes = [os.path.join(sam, "system/libsam"), os.path.join(sam, "system/CMSIS/CMSIS/Include"),
                os.path.join(sam, "system/CMSIS/Device/ATMEL"), os.path.join(sam, "cores/arduino"),
                variant, os.path.join(sam, "libraries/SPI/src"), os.path.join(wifi, "src"),
                os.path.join(sd, "src"), os.path.join(ROOT, "firmware/src/due"), os.path.join(out, "generated")]
    includes += [d.rstrip("/") for d in sorted(glob.glob(os.path.join(ROOT, "firmware/lib/*/")))]
    common = ["-g", "-Os", "-ffunction-sections", "-fdata-sections", "-nostdlib",
              "--param", "max-inline-insns-single=500"] + cpu
    # platformio.ini: build_flags (-Wall -Wextra, -O2 -flto -ffat-lto-objects) reach every file
    pio = ["-Wall", "-Wextra", "-O2", "-flto", "-ffat-lto-objects"]
    inc = ["-I" + i for i in includes]
    cflags = common + ["-std=gnu11", "-Dprintf=iprintf"] + defines + pio + inc
    cxxflags = (common + ["-std=gnu++11", "-fno-threadsafe-statics", "-fno-rtti", "-fno-exceptions"]
                + defines + pio + inc)
    asflags = ["-g", "-x", "assembler-with-cpp"] + cpu + defines + inc
    ldflags = (cpu + ["-Os", "-Wl,--gc-sections", "-O2", "-flto=auto", "--specs=nano.specs",
                      "-T" + os.path.join(variant, "linker_scripts/gcc/flash.ld"),
                      "-Wl,--cref", "-Wl,--check-sections", "-Wl,--entry=Reset_Handler",
                      "-Wl,--unresolved-symbols=report-all", "-Wl,--warn-common",
                      "-Wl,--warn-section-align"]
               + ["-u" + s for s in ("_sbrk", "link", "_close", "_fstat", "_isatty", "_lseek",
                                     "_read", "_write", "_exit", "kill", "_getpid")])
    syslib = os.path.join(variant, "libsam_sam3x8e_gcc_rel.a")
    return cflags, cxxflags, asflags, ldflags, syslib


def write_ninja(srcs, out):
    sam, wifi, sd = srcs["sam"], srcs["wifi"], srcs["sd"]
    cflags, cxxflags, asflags, ldflags, syslib = flags(sam, wifi, sd, out)
    q = lambda args: " ".join(shlex.quote(a) for a in args)  # noqa: E731
    lines = [
        "# generated by scripts/due_build.py: do not edit",
        "cflags = " + q(cflags).replace("$", "$$"),
        "cxxflags = " + q(cxxflags).replace("$", "$$"),
        "asflags = " + q(asflags).replace("$", "$$"),
        "ldflags = " + q(ldflags).replace("$", "$$"),
        "rule cc\n  command = arm-none-eabi-gcc $cflags -MMD -MF $out.d -c $in -o $out\n  depfile = $out.d\n  deps = gcc\n  description = CC $in",
        "rule cxx\n  command = arm-none-eabi-g++ $cxxflags -MMD -MF $out.d -c $in -o $out\n  depfile = $out.d\n  deps = gcc\n  description = CXX $in",
        "rule as\n  command = arm-none-eabi-gcc $asflags -MMD -MF $out.d -c $in -o $out\n  depfile = $out.d\n  deps = gcc\n  description = AS $in",
        "rule ar\n  command = rm -f $out && arm-none-eabi-gcc-ar rcs $out $in\n  description = AR $out",
        "rule link\n  command = arm-none-eabi-g++ $ldflags -Wl,-Map,$map -o $out -Wl,--start-group $in $libs -Wl,--end-group -lm -lgcc\n  description = LINK $out",
        "rule bin\n  command = arm-none-eabi-objcopy -O binary $in $out\n  description = BIN $out",
    ]
    archives, app_objs = [], []
    for group, files in _sources(sam, wifi, sd).items():
        objs = []
        for src in files:
            base = {"core": sam, "SPI": sam, "WiFi": wifi, "SD": sd, "app": ROOT}[group]
            rel = os.path.relpath(src, base).replace("/", "_")
            obj = os.path.join(out, "obj", group, rel + ".o")
            rule = "cc" if src.endswith(".c") else "as" if src.endswith(".S") else "cxx"
            lines.append("build %s: %s %s" % (_ninja_escape(obj), rule, _ninja_escape(src)))
            if group == "app" and src.endswith("perseus_version.cpp"):
                lines[-1] += " || " + _ninja_escape(os.path.join(out, "generated/perseus_build_version.h"))
            objs.append(obj)
        if group == "app":
            app_objs = objs
        else:
            a = os.path.join(out, "lib%s.a" % group)
            lines.append("build %s: ar %s" % (_ninja_escape(a), " ".join(_ninja_escape(o) for o in objs)))
            archives.append(a)
    elf = os.path.join(out, "perseus-due.elf")
    lines.append("build %s: link %s | %s" % (_ninja_escape(elf), " ".join(_ninja_escape(o) for o in app_objs),
                                             " ".join(_ninja_escape(a) for a in archives + [syslib])))
    lines.append("  libs = " + " ".join(_ninja_escape(shlex.quote(a)) for a in archives + [syslib]))
    lines.append("  map = " + _ninja_escape(os.path.join(out, "perseus-due.map")))
    lines.append("build %s: bin %s" % (_ninja_escape(os.path.join(out, "perseus-due.bin")), _ninja_escape(elf)))
    text = "\n".join(lines) + "\n"
    path = os.path.join(out, "build.ninja")
    try:
        with open(path) as f:
            if f.read() == text:
                return path
    except OSError:
        pass
    with open(path, "w") as f:
        f.write(text)
    return path


def project_warnings(output):
    """(the warning lines naming a file of this repository, how many name any other file)."""
    ours, theirs = [], 0
    for line in output.splitlines():
        m = re.match(r"^(\S+?):\d+:(\d+:)? warning:", line)
        if not m:
            continue
        if os.path.abspath(m.group(1)).startswith(ROOT + os.sep):
            ours.append(line)
        else:
            theirs += 1
    return ours, theirs


def sizes(elf):
    """(flash, static RAM) in bytes from arm-none-eabi-size: flash = text + data, RAM = data + bss."""
    p = subprocess.run(["arm-none-eabi-size", elf], capture_output=True, text=True, check=True)
    text, data, bss = (int(x) for x in p.stdout.splitlines()[-1].split()[:3])
    return text + data, data + bss


def main(argv=None):
    ap = argparse.ArgumentParser(description="Build the Arduino Due image (docs/building.md section 10).")
    ap.add_argument("--out", default=os.path.join(ROOT, "build/due"), help="build folder (default build/due)")
    ap.add_argument("--jobs", type=int, default=2, help="parallel compiles (default 2)")
    ap.add_argument("--locate", action="store_true", help="print the source folders found and stop")
    try:
        args = ap.parse_args(argv)
    except SystemExit as e:
        return EXIT_USAGE if e.code else 0
    if args.jobs < 1:
        print("due-build: --jobs must be at least 1, not %d" % args.jobs, file=sys.stderr)
        return EXIT_USAGE
    try:
        srcs = locate()
    except SourcesMissing as e:
        print("due-build: the Due image needs the Arduino SAM core %s, WiFi %s and SD %s sources:\n%s\n%s"
              % (SAM_VERSION, WIFI_VERSION, SD_VERSION, "\n".join("  " + l for l in str(e).splitlines()),
                 INSTALL_HINT), file=sys.stderr)
        return EXIT_NO_SOURCES
    if args.locate:
        for k in ("sam", "wifi", "sd"):
            print("%s %s" % (k, srcs[k]))
        return 0
    missing = [t for t in ("arm-none-eabi-gcc", "arm-none-eabi-g++", "arm-none-eabi-gcc-ar",
                           "arm-none-eabi-objcopy", "arm-none-eabi-size", "ninja") if not shutil.which(t)]
    if missing:
        print("due-build: missing tools: %s\n  run scripts/ensure_deps.sh (Debian: gcc-arm-none-eabi, "
              "binutils-arm-none-eabi, libnewlib-arm-none-eabi, ninja-build)" % " ".join(missing), file=sys.stderr)
        return EXIT_NO_TOOLS
    out = os.path.abspath(args.out)
    os.makedirs(os.path.join(out, "generated"), exist_ok=True)
    # One build of a folder at a time: a test that builds the image while `make due`
    # does wrote the same objects twice over (lto1: Bus error, then a stale image).
    import fcntl
    lock = open(os.path.join(out, ".lock"), "w")
    fcntl.flock(lock, fcntl.LOCK_EX)
    import fw_version  # scripts/, beside this file: on the path wherever due_build is
    fw_version.write_header(os.path.join(out, "generated/perseus_build_version.h"), fw_version.describe(ROOT))
    ninja = write_ninja(srcs, out)
    # The core and libraries warn by the thousand under -Wall -Wextra (as under PlatformIO); the
    # whole output goes to build.log and only the project's own warnings are shown.
    log = os.path.join(out, "build.log")
    p = subprocess.run(["nice", "ninja", "-f", ninja, "-j", str(args.jobs)], cwd=out,
                       stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, errors="replace")
    with open(log, "w") as f:
        f.write(p.stdout)
    ours, theirs = project_warnings(p.stdout)
    for line in ours:
        print(line)
    if theirs:
        print("due-build: %d warnings from the SAM core, WiFi and SD sources (in %s)"
              % (theirs, os.path.relpath(log, os.getcwd())))
    if p.returncode != 0:
        errors = [l for l in p.stdout.splitlines() if "error" in l or l.startswith("FAILED")]
        print("\n".join(errors[-40:]) or p.stdout[-4000:], file=sys.stderr)
        print("due-build: FAIL: the build failed (the whole output: %s)" % log, file=sys.stderr)
        return EXIT_BUILD
    elf = os.path.join(out, "perseus-due.elf")
    flash, ram = sizes(elf)
    print("due-build: %s: flash %d B (%.1f%% of 512 KB), static RAM %d B (%.1f%% of 96 KB; budget %d B)"
          % (os.path.relpath(elf, os.getcwd()), flash, flash * 100.0 / FLASH_MAX, ram, ram * 100.0 / 98304,
             STATIC_RAM_MAX))
    if ram > STATIC_RAM_MAX:
        print("due-build: FAIL: static RAM %d B is above the 48 KB budget (%d B)\n"
              "  the biggest: arm-none-eabi-nm --size-sort -C %s | tail" % (ram, STATIC_RAM_MAX, elf),
              file=sys.stderr)
        return EXIT_OVER_BUDGET
    if flash > FLASH_MAX:
        print("due-build: FAIL: flash %d B does not fit the 512 KB" % flash, file=sys.stderr)
        return EXIT_OVER_BUDGET
    print("due-build: ok, %d B of static RAM left under the budget" % (STATIC_RAM_MAX - ram))
    return 0


if __name__ == "__main__":
    sys.exit(main())
