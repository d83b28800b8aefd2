#!/bin/sh
# rustc wrapper of the fuzz build (set in fuzz/.cargo/config.toml): compiles the csv_core
# crate without `-sanitizer-coverage-trace-compares`. The csv crate builds csv_core's parser
# table (a DFA) anew for every reader, that is for every CSV file read; with its comparisons
# traced that took half of each execution of dataset_csv and three quarters of reference_csv,
# for no signal (the table is the same every time). csv_core keeps its edge coverage.
rustc="$1"
shift
case " $* " in
*" --crate-name csv_core "*)
    for a do
        shift
        case "$a" in
        -Cllvm-args=-sanitizer-coverage-trace-compares) ;;
        *) set -- "$@" "$a" ;;
        esac
    done
    ;;
esac
exec "$rustc" "$@"
