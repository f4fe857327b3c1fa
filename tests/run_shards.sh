#!/bin/sh
# make check: runs the Check binary as N shards side by side (tests/check_main.c), each
# shard's output kept in build/.../shard_K.log and printed when all are done; fails if any
# shard fails. N = 1 (or CK_RUN_SUITE set) runs the binary once, as is.
# usage: run_shards.sh BINARY N
set -u
bin=$1
n=$2
if [ "$n" -le 1 ] || [ -n "${CK_RUN_SUITE:-}" ]; then
  exec "$bin"
fi
dir=$(dirname "$bin")
pids=""
k=0
while [ "$k" -lt "$n" ]; do
  "$bin" "$k" "$n" > "$dir/shard_$k.log" 2>&1 &
  pids="$pids $!"
  k=$((k + 1))
done
rc=0
k=0
for p in $pids; do
  if ! wait "$p"; then rc=1; fi
  echo "--- shard $k of $n"
  cat "$dir/shard_$k.log"
  k=$((k + 1))
done
[ "$rc" -eq 0 ] && echo "make check: all $n shards passed" || echo "make check: a shard FAILED" >&2
exit "$rc"
