#!/usr/bin/env bash
# CTest checks of bench/workload_bench (bench/CMakeLists.txt):
#   workload_bench_test.sh BIN tiny       a tiny shape, fixed λ and free-run CV: exits 0, prints every stage;
#                                         --whole-only=on: only the build and the whole call
#   workload_bench_test.sh BIN bad_flags  bad flags: exit code 2, the flag's name in the message
set -euo pipefail
bin=$1
mode=$2
fail() { echo "FAIL: $*" >&2; exit 1; }

tiny=(--n=50 --reservoirs=2 --train-steps=300 --test-steps=100 --washout=20 --repetitions=1)
case $mode in
  tiny)
    for extra in "" "--lambda-grid=1e-6:1e-2:3 --folds=3 --validation=free_run --cv-steps=30 --precision=float --sequences=2"; do
      # shellcheck disable=SC2086
      out=$("$bin" "${tiny[@]}" $extra 2>&1) || fail "exit code $? with '$extra': $out"
      for stage in build whole harvest gram solve free_run; do
        grep -Eq "^$stage +[0-9]" <<<"$out" || fail "stage $stage missing with '$extra': $out"
      done
      grep -q "^# predicted peak" <<<"$out" || fail "no predicted peak: $out"
      grep -q "^# measured whole peak" <<<"$out" || fail "no measured peak: $out"
    done
    # --whole-only=on: the build and the whole call, none of the separate stages
    out=$("$bin" "${tiny[@]}" --whole-only=on 2>&1) || fail "exit code $? with --whole-only=on: $out"
    for stage in build whole; do grep -Eq "^$stage +[0-9]" <<<"$out" || fail "--whole-only: $stage missing: $out"; done
    for stage in harvest gram solve free_run; do
      if grep -Eq "^$stage +[0-9]" <<<"$out"; then fail "--whole-only: $stage ran: $out"; fi
    done
    ;;
  bad_flags)
    # each case: the flag, then the command line
    while IFS='|' read -r flag args; do
      # shellcheck disable=SC2086
      if err=$("$bin" "${tiny[@]}" $args 2>&1); then fail "'$args' succeeded"; else rc=$?; fi
      [[ $rc == 2 ]] || fail "'$args' exited $rc, expected 2: $err"
      grep -qF -- "$flag" <<<"$err" || fail "'$args': message does not name $flag: $err"
    done <<'CASES'
--n|--n=abc
--n|--n=0
--reservoirs|--reservoirs=-3
--precision|--precision=half
--feedback|--feedback=maybe
--lambda-grid|--lambda-grid=1e-6:1
--lambda-grid|--lambda-grid=1e-2:1e-6:3
--folds|--folds=1
--washout|--washout=400
--nnz-per-row|--nnz-per-row=60
--nnz-per-row|--nnz-per-row=4 --connectivity=0.1
--validation|--validation=free_run
--bogus|--bogus=1
--threads|--threads
--whole-only|--whole-only=yes
CASES
    ;;
  *) fail "unknown mode $mode" ;;
esac
echo ok
