#!/usr/bin/env bash
# The Java types jar decodes what the C++ side encodes, field for field.
# Usage: check_types.sh ENCODER JAVA CLASSPATH WORKDIR [SEED]
set -euo pipefail
encoder="$1" java="$2" cp="$3" work="$4" seed="${5:-$RANDOM}"
mkdir -p "$work"
"$encoder" "$work" "$seed"
status=0
for t in target_pose_t configuration_t status_t actuator_command_t actuator_state_t command_t configuration_target_t; do
  "$java" -cp "$cp" DecodeCheck "$t" "$work/$t.bin" | sort > "$work/$t.java.txt"
  sort "$work/$t.txt" > "$work/$t.cpp.txt"
  n=$(wc -l < "$work/$t.cpp.txt")
  if [ "$n" -lt 3 ] || ! diff -u "$work/$t.cpp.txt" "$work/$t.java.txt"; then
    echo "FAIL $t (seed $seed): the Java decode differs from what C++ encoded" >&2; status=1
  else
    echo "ok   $t: $n fields decoded by the jar's class equal the C++ values (seed $seed)"
  fi
done
exit $status
