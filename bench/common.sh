# Sourced by the replay benchmarks (bench.sh, spread.sh) from the project
# root: where the shared benchmark and the replay tool are, and a check that
# the shared files a script needs are there (they sit beside the project).
# $BUILD picks the configuration (make passes it: make FIXED=1 bench).
shared=../shared/bench
build=${BUILD:-build}
replay=$build/bin/fgslam-replay

need_shared()
{
    for f in "$@"; do
        if [ ! -f "$shared/$f" ]; then
            echo "bench: $shared/$f not found (the shared benchmark sits beside the project)" >&2
            exit 1
        fi
    done
}
