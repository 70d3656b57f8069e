#!/bin/sh
# Runs every cmocka test binary given, prints each summary, then one closing line
# (the shell tests in tests/*.sh run from .ci/run)
# with the number of test cases passed and failed.
# $FGS_TEST_RUNNER (e.g. "qemu-i386 -cpu pentium3", set by make for cross
# builds) prefixes each run. $FGS_TEST_FRAGILE names test cases whose failure
# is reported but not counted (CI sets it for the configurations where a
# seed-dependent quality test is known to fail; see .ci/run): a binary whose
# failed cases are all in that list does not fail the run, anything else does.
# Test cases a suite skips (FGS_TEST_SKIP, read by the suites that honour it)
# are listed.
pass=0; fail=0; fragile=0; bad=""; soft=""; skipped=""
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
        if [ -z "$f" ]; then
            fail=$((fail + 1)); bad="$bad $t"; continue
        fi
        names=$(sed -n '/listed below:/,$s/^\[  FAILED  \] \(test_[A-Za-z0-9_]*\)$/\1/p' "$out" | sort -u)
        hard=0
        for n in $names; do
            case " ${FGS_TEST_FRAGILE:-} " in
            *" $n "*) fragile=$((fragile + 1)); soft="$soft $n" ;;
            *) hard=$((hard + 1)) ;;
            esac
        done
        fail=$((fail + hard))
        [ "$hard" -gt 0 ] && bad="$bad $t"
    fi
done
rm -f "$out"
[ -n "$bad" ] && echo "failing:$bad"
[ -n "$soft" ] && echo "known fragile, failed but not counted:$soft"
[ -n "$skipped" ] && echo "skipped (FGS_TEST_SKIP):$skipped"
if [ "$fragile" -gt 0 ]; then
    echo "tests: $pass passed, $fail failed, $fragile known-fragile failed"
else
    echo "tests: $pass passed, $fail failed"
fi
[ -z "$bad" ]
