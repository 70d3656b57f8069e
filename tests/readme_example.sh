#!/bin/sh
# Installs into a temporary prefix and builds the README's C example against
# it with pkg-config: the documented way of linking must keep working. A
# program of the core alone links without the tools' and the port's
# libraries (zlib, stb, libserialport), and installing the core builds
# nothing else; a program of the port links with fgslam-port.pc.
# $FGS_MAKE_ARGS selects the configuration installed (FIXED=1: pkg-config
# then carries -DFGS_FIXED=1).
set -eu
cd "$(dirname "$0")/.."
prefix=$(mktemp -d)
trap 'rm -rf "$prefix"' EXIT
# shellcheck disable=SC2086 # $FGS_MAKE_ARGS: a configuration, e.g. FIXED=1
make -s install PREFIX="$prefix" ${FGS_MAKE_ARGS:-} >/dev/null
# installing the core compiles src/ alone (a dry run into an empty build directory)
# shellcheck disable=SC2086
make -n install-core PREFIX="$prefix/dry" BUILD="$prefix/dry-build" ${FGS_MAKE_ARGS:-} >"$prefix/dry.txt"
if grep -E ' (tools|port|tests)/|-l(z|stb|serialport)\b' "$prefix/dry.txt"; then
    echo "readme example: make install-core builds more than the core (above)"; exit 1
fi
pc() { PKG_CONFIG_PATH="$prefix/lib/pkgconfig" pkg-config "$@"; }
if pc --libs --static fgslam | grep -E -- '-l(z|stb|serialport)\b'; then
    echo "readme example: fgslam.pc links a host tool's or the port's library"; exit 1
fi
sed -n '/^```c$/,/^```$/p' README.md | sed '1d;$d' >"$prefix/app.c"
# the example's data source is the user's: a stub that yields no scans
printf 'static int get_scan_and_odometry(fgs_scan *s, fgs_pose *o) { (void)s; (void)o; return 0; }\n' >"$prefix/stub.h"
sed -i 's|#include <stdio.h>|#include <stdio.h>\n#include "stub.h"|' "$prefix/app.c"
# shellcheck disable=SC2046 # pkg-config's flags, one word each
cc -std=c99 -Wall -Wextra -Werror -pedantic -I"$prefix" "$prefix/app.c" $(pc --cflags --libs fgslam) -o "$prefix/app"
if readelf -d "$prefix/app" | grep -E 'NEEDED.*lib(z|stb|serialport)'; then
    echo "readme example: the core's program needs a library of the tools or the port (above)"; exit 1
fi
set +e
"$prefix/app"
rc=$?
set -e
[ "$rc" -eq 2 ] || { echo "readme example: exit $rc, expected 2 (empty map)"; exit 1; }

# the port: its codecs and serial transport from libfgslam-port.a
cat >"$prefix/port.c" <<'EOF'
#include <fgslam/lms200.h>
#include <fgslam/serial.h>
int main(void)
{
    static const uint8_t frame[] = {0x02, 0x80, 0x01, 0x00, 0x20};
    fgs_serial s;
    fgs_serial_init(&s);
    fgs_serial_close(&s);
    return fgs_lms_crc(frame, sizeof frame) != 0 && !fgs_serial_is_open(&s) ? 0 : 1;
}
EOF
# shellcheck disable=SC2046
cc -std=c99 -Wall -Wextra -Werror -pedantic "$prefix/port.c" $(pc --cflags --libs fgslam-port) -o "$prefix/port"
"$prefix/port" || { echo "readme example: the port's program failed"; exit 1; }
echo "readme example: builds against the installed library and runs, with no zlib, stb or libserialport;"
echo "readme example: a program of the port links with fgslam-port.pc"
