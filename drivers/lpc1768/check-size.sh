#!/bin/sh
# The firmware's budget (SPEC §8): at most 32 KiB of flash (text + data) and
# 8 KiB of RAM for data + bss. The stack comes out of the rest of the part's
# 32 KiB and is not in these figures (the sample path's is measured on the M3
# by tests/m3: m3_stack_bytes_per_sample_path).
#   check-size.sh ELF
set -eu
elf=$1
set -- $(arm-none-eabi-size "$elf" | awk 'NR == 2 { print $1, $2, $3 }')
flash=$(( $1 + $2 )) ram=$(( $2 + $3 ))
echo "imufuse-lpc1768: flash $flash of 32768 bytes, RAM $ram of 8192 bytes (data + bss; stack not counted)"
[ "$flash" -le 32768 ] || { echo "check-size: flash over budget" >&2; exit 1; }
[ "$ram" -le 8192 ] || { echo "check-size: RAM over budget" >&2; exit 1; }
