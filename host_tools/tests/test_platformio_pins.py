"""platformio.ini pins the Due build to exact versions, and docs/building.md
(its "Tested versions" table and the arduino-cli commands) names the same ones."""
import configparser
import os
import re

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
INI = os.path.join(ROOT, "platformio.ini")
DOC = os.path.join(ROOT, "docs", "building.md")

# atmelsam release -> the framework-arduino-sam (= Arduino SAM core) its platform.json asks for.
# From platformio/platform-atmelsam's tags: every release 4.1.0 ... 8.3.0 has "~1.6.12".
ATMELSAM_FRAMEWORK = {"4.1.0": "1.6.12", "5.0.0": "1.6.12", "6.0.0": "1.6.12", "7.0.0": "1.6.12",
                      "8.0.0": "1.6.12", "8.1.0": "1.6.12", "8.2.0": "1.6.12", "8.2.1": "1.6.12",
                      "8.3.0": "1.6.12"}
CORE = "1.6.12"
LIBS = {"SD": "1.3.0", "WiFi": "1.2.7"}
EXACT = re.compile(r"^\d+\.\d+\.\d+$")


def ini():
    cp = configparser.ConfigParser(interpolation=None, inline_comment_prefixes=(";",))
    cp.read(INI)
    return cp


def lib_deps(cp):
    """{name: (owner, version)} of [env:due] lib_deps."""
    out = {}
    for line in cp["env:due"]["lib_deps"].split("\n"):
        line = line.strip()
        if not line:
            continue
        m = re.match(r"^([\w.-]+)/([\w.-]+)@(\S+)$", line)
        assert m, "lib_deps entry %r is not owner/name@version" % line
        out[m.group(2)] = (m.group(1), m.group(3))
    return out


def platform_version(cp):
    m = re.match(r"^platformio/atmelsam@(\S+)$", cp["env:due"]["platform"].strip())
    assert m, "platform %r is not platformio/atmelsam@VERSION" % cp["env:due"]["platform"]
    return m.group(1)


def test_the_due_platform_is_pinned_exactly_to_the_sam_core_1_6_12():
    v = platform_version(ini())
    assert EXACT.match(v), "atmelsam@%s is a range, not one version" % v
    assert ATMELSAM_FRAMEWORK.get(v) == CORE, "atmelsam %s does not bring the SAM core %s" % (v, CORE)


def test_libraries_are_named_with_owner_and_exact_version():
    deps = lib_deps(ini())
    assert set(deps) == set(LIBS)
    for name, (owner, version) in deps.items():
        assert owner == "arduino-libraries", name
        assert EXACT.match(version), "%s@%s is a range" % (name, version)
        assert version == LIBS[name], name


def test_building_md_names_the_same_versions():
    cp = ini()
    doc = open(DOC).read()
    table = doc[doc.index("### Tested versions"):doc.index("## 2.")]
    assert "`platform = platformio/atmelsam@%s`" % platform_version(cp) in table
    assert "| Arduino SAM core | %s" % CORE in table
    assert "`arduino:sam@%s`" % CORE in table
    for name, (owner, version) in lib_deps(cp).items():
        assert "`%s/%s@%s`" % (owner, name, version) in table, name
        assert "`%s@%s`" % (name, version) in table, name
    # the arduino-cli commands pin the same
    assert "arduino-cli core install arduino:sam@%s" % CORE in doc
    m = re.search(r"arduino-cli lib install (.+)", doc)
    assert m and sorted(m.group(1).split()) == sorted("%s@%s" % (n, v) for n, (_, v) in lib_deps(cp).items())
    # no stale unpinned advice left
    assert "@^" not in doc and "@~" not in doc


def test_the_version_script_is_wired_into_every_environment():
    cp = ini()
    scripts = cp["env"]["extra_scripts"].split()
    assert "pre:scripts/pio_fw_version.py" in scripts
    assert os.path.isfile(os.path.join(ROOT, "scripts", "pio_fw_version.py"))


def test_due_build_and_the_m3_images_share_one_optimisation_level():
    # the CPU figures of docs/performance.md are counted on the m3 images:
    # they only hold if the Due is built with the same -O level
    cp = ini()
    due = cp["env:due"]
    assert "-Os" in due["build_unflags"].split()
    assert "-O2" in due["build_flags"].split()
    script = open(os.path.join(ROOT, "scripts", "m3_image.sh")).read()
    flags = re.search(r"^CXXFLAGS=\((.*?)\)\s*$", script, re.M | re.S).group(1).split()
    assert "-O2" in flags and "-Os" not in flags


def test_due_build_and_the_m3_images_share_link_time_optimisation():
    # the same for LTO: the Due compiles fat LTO objects and links with
    # -flto (scripts/pio_lto.py), and so do the m3 images
    cp = ini()
    due = cp["env:due"]
    assert {"-flto", "-ffat-lto-objects"} <= set(due["build_flags"].split())
    assert "scripts/pio_lto.py" in due["extra_scripts"].split()
    assert "${env.extra_scripts}" in due["extra_scripts"].split()  # the version script kept
    lto = open(os.path.join(ROOT, "scripts", "pio_lto.py")).read()
    assert re.search(r"LINKFLAGS=\[[^]]*\"-flto\"", lto) and '"-O2"' in lto
    script = open(os.path.join(ROOT, "scripts", "m3_image.sh")).read()
    lflags = re.search(r"^LTOFLAGS=\((.*?)\)\s*$", script, re.M | re.S).group(1).split()
    assert {"-flto", "-ffat-lto-objects"} <= set(lflags)
    cflags = re.search(r"^CXXFLAGS=\((.*?)\)\s*$", script, re.M | re.S).group(1).split()
    assert '"${LTOFLAGS[@]}"' in cflags
    assert re.search(r'^"\$CXX" .*-flto', script, re.M), "the m3 image links with -flto"


# --- the native test env as a lab machine's PlatformIO runs it (issue 24 §10) ---

def _std(flags):
    m = re.findall(r"-std=(?:gnu|c)\+\+(\d+)", flags)
    return int(m[-1]) if m else None


def _values(text):
    return [v.strip() for v in re.split(r"[,\n]", text or "") if v.strip()]


def test_the_native_googletest_builds_with_the_native_standard():
    cp = ini()
    native = cp["env:native"]
    assert native.get("test_framework") == "googletest"
    std = _std(native.get("build_flags", "").replace("${env.build_flags}", cp["env"]["build_flags"]))
    pins = [d for d in _values(native.get("lib_deps")) if d.startswith("google/googletest")]
    assert pins, "no googletest pin: PlatformIO fetches google/googletest@^1.17.0 (C++17)"
    m = re.match(r"^google/googletest@(\d+)\.(\d+)\.(\d+)$", pins[0])
    assert m, "googletest pin %r is not one exact version" % pins[0]
    needs = 11 if (int(m.group(1)), int(m.group(2))) <= (1, 12) else 14 if int(m.group(2)) < 17 else 17
    assert std is not None and std >= needs, "googletest %s needs C++%d, the native env builds C++%s" % (
        pins[0], needs, std)


def test_the_tests_are_listed_only_under_native():
    cp = ini()
    assert _values(cp["env:due"].get("test_ignore")) == ["*"], "the due env would run the suites with Unity"


def test_test_ignore_names_exactly_the_folders_that_are_not_tests():
    cp = ini()
    ignored = set(_values(cp["env:native"].get("test_ignore")))
    tests_dir = os.path.join(ROOT, cp["platformio"]["test_dir"])
    folders = {d for d in os.listdir(tests_dir) if os.path.isdir(os.path.join(tests_dir, d))}
    assert not ignored - folders, "test_ignore names folders that do not exist: %s" % sorted(ignored - folders)
    assert not {d for d in ignored if d.startswith("test_")}, "test_ignore hides a suite"
    helpers = {d for d in folders if not d.startswith("test_")}
    assert helpers == ignored, "not ignored, not a suite: %s" % sorted(helpers - ignored)
