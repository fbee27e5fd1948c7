# PlatformIO extra script (platformio.ini [env:due]: extra_scripts): link-time
# optimisation needs -flto, and the -O level, at the link as well, and
# build_flags reach only the compiler (docs/building.md, "Link-time
# optimisation"). The objects are fat (-ffat-lto-objects in build_flags), so
# the archives PlatformIO makes of the framework and the libraries with plain
# `ar` still link: without the LTO plugin they are ordinary code.
Import("env")  # noqa: F821 (SCons provides it)

env.Append(LINKFLAGS=["-O2", "-flto"])  # noqa: F821
