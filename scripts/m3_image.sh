#!/usr/bin/env bash
# Builds every portable firmware library for the Due's CPU (Cortex-M3,
# gnu++11, no exceptions, no RTTI, -Werror), links them into one image with
# newlib-nano, refuses the image if anything pulled in the heap, and prints
# its flash and RAM use. A C++14 construct or a stray `new` fails here.
set -euo pipefail
top=$(cd "$(dirname "$0")/.." && pwd)
out=${1:-$top/build/m3}
mkdir -p "$out/obj"

CXX=arm-none-eabi-g++
CPUFLAGS=(-mcpu=cortex-m3 -mthumb)
# link-time optimisation, as platformio.ini builds the Due (fat objects: an
# archive or link without the LTO plugin still gets ordinary code)
LTOFLAGS=(-flto -ffat-lto-objects)
CXXFLAGS=("${CPUFLAGS[@]}" -std=gnu++11 -fno-exceptions -fno-rtti -fno-threadsafe-statics
          -O2 "${LTOFLAGS[@]}" -ffunction-sections -fdata-sections -Wall -Wextra -Werror)
includes=()
for d in "$top"/firmware/lib/*/; do includes+=(-I "${d%/}"); done

sources=()
while IFS= read -r f; do sources+=("$f"); done < <(find "$top/firmware/lib" "$top/tests_native/m3_image" -name '*.cpp' | sort)

objs=()
pids=()
for src in "${sources[@]}"; do
  rel=${src#"$top"/}
  obj="$out/obj/${rel//\//_}.o"
  objs+=("$obj")
  "$CXX" "${CXXFLAGS[@]}" "${includes[@]}" -MD -c "$src" -o "$obj" &
  pids+=($!)
  if (( ${#pids[@]} >= 4 )); then wait "${pids[0]}"; pids=("${pids[@]:1}"); fi
done
for p in "${pids[@]}"; do wait "$p"; done

elf="$out/perseus-m3.elf"
"$CXX" "${CPUFLAGS[@]}" -O2 -flto=auto --specs=nano.specs --specs=nosys.specs -Wl,--gc-sections \
  -T "$top/tests_native/m3_image/sam3x8e.ld" -Wl,-Map="$out/perseus-m3.map" \
  "${objs[@]}" -lm -o "$elf" -Wl,--trace > "$out/link.trace"

# No heap after start-up: the image must not contain the allocator at all.
heap=$(arm-none-eabi-nm "$elf" | awk '$3 ~ /^(malloc|_malloc_r|calloc|_calloc_r|realloc|_realloc_r|_Znwj|_Znaj|_ZnwjRKSt9nothrow_t)$/ {print $3}' | sort -u | tr '\n' ' ')
if [ -n "$heap" ]; then
  echo "m3-image: FAIL: the firmware links heap allocation: $heap" >&2
  echo "  (see $out/perseus-m3.map for who pulls it in)" >&2
  exit 1
fi

read -r text data bss _ < <(arm-none-eabi-size "$elf" | tail -n 1)
flash=$((text + data))
ram=$((data + bss))
awk -v f="$flash" -v r="$ram" 'BEGIN { printf "m3-image: Cortex-M3 build of the portable firmware: flash %d bytes (%.1f%% of 512 KB), static RAM %d bytes (%.1f%% of 96 KB)\n", f, f*100/524288, r, r*100/98304 }'

# The budget: the whole Due image (this firmware + the board layer + the
# Arduino SAM core 1.6.12, WiFi 1.2.7 and SD 1.3.0) must keep static RAM
# <= 48 KB = 49152 B, half the chip, the rest for the stacks. The board layer
# and core take their share on top of this image; measured on the same tree
# (d9f84eb) with the real Due build (by hand, not in CI: SAM core + WiFi + SD,
# arm-none-eabi-gcc 12, newlib-nano): 63132 B static RAM there, 56308 B here,
# so the share was 6824 B; at -O2 (17183cc) 48176 B there, 41348 B here:
# 6828 B (docs/building.md). Budget: 49152 - 6828 = 42324 B.
DUE_STATIC_RAM_MAX=49152
DUE_BOARD_AND_CORE_RAM=6828
budget=$((DUE_STATIC_RAM_MAX - DUE_BOARD_AND_CORE_RAM))
if (( ram > budget )); then
  echo "m3-image: FAIL: static RAM $ram B is above the budget of $budget B" \
       "(48 KB for the whole Due image minus $DUE_BOARD_AND_CORE_RAM B of board layer and core)" >&2
  echo "  the biggest: arm-none-eabi-nm --size-sort -C $elf | tail" >&2
  exit 1
fi
echo "m3-image: static RAM budget $budget B (48 KB Due image - $DUE_BOARD_AND_CORE_RAM B board layer + core): ok, $((budget - ram)) B left"
