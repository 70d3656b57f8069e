#!/bin/sh
# Runs every cmocka test binary given, prints each summary, then one closing line
# (the shell tests in tests/*.sh run from .ci/run)
# with the number of test cases passed and failed.
# $FGS_TEST_RUNNER (e.g. "qemu-i386 -cpu pentium3", set by make for cross
# builds) prefixes each run. Test cases a suite skips (FGS_TEST_SKIP, read by
# the suites that honour it) are listed.
pass=0; fail=0; bad=""; skipped=""
out=$(mktemp)
for t in "$@"; do
    echo "== $t"
    # shellcheck disable=SC2086 # the runner is a command with arguments
    ${FGS_TEST_RUNNER:-} "$t" >"$out" 2>&1
    rc=$?
    cat "$out"
    p=$(sed -n 's/^\[  PASSED  \] \([0-9]*\) test(s)\./\1/p' "$out" | tail -n 1)
    f=$(sed -n 's/^\[  FAILED  \] \([0-9]*\) test(s), listed below:/\1/p' "$out" | tail -n 1)
    pass=$((pass + ${p:-0}))
    skipped="$skipped$(sed -n 's/^\[  SKIPPED \] \(test_[A-Za-z0-9_]*\)$/ \1/p' "$out" | sort -u | tr -d '\n')"
    if [ "$rc" -ne 0 ]; then
        # a crash prints no summary: count the binary as one failure
        fail=$((fail + ${f:-1})); bad="$bad $t"
    fi
done
rm -f "$out"
[ -n "$bad" ] && echo "failing:$bad"
[ -n "$skipped" ] && echo "skipped (FGS_TEST_SKIP):$skipped"
echo "tests: $pass passed, $fail failed"
[ -z "$bad" ]
