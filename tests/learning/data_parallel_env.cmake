# Two data-parallel ranks on localhost started through PyTorch's launch variables alone (what
# torchrun or a Slurm script sets), without vc3d's launcher:
#   1. 2 ranks train the same run as one process (parameters within 1e-5 of the largest);
#      checked by the worker itself;
#   2. a rank killed mid-run makes the other exit non-zero with a message naming its rank;
#   3. a rank that stops answering makes the other exit non-zero after the 2 s timeout.
# Run by CTest when c10d's Gloo backend is built. -D WORKER=... -D WORK=...
file(REMOVE_RECURSE ${WORK})
file(MAKE_DIRECTORY ${WORK})
string(RANDOM LENGTH 4 ALPHABET 0123456789 r)
math(EXPR port "20000 + ${r}")
set(common --steps 15 --batch 12 --models linear,bn --optimizers adam)

# Runs `args` as ranks 0 and 1 at once (one pipeline: the two processes run concurrently).
macro(run_two args0 args1)
  math(EXPR port "${port} + 1")
  set(env MASTER_ADDR=127.0.0.1 MASTER_PORT=${port} WORLD_SIZE=2)
  string(TIMESTAMP t0 "%s")
  execute_process(
    COMMAND ${CMAKE_COMMAND} -E env ${env} RANK=0 LOCAL_RANK=0 ${WORKER} ${args0}
    COMMAND ${CMAKE_COMMAND} -E env ${env} RANK=1 LOCAL_RANK=1 ${WORKER} ${args1}
    RESULTS_VARIABLE rcs ERROR_VARIABLE log OUTPUT_QUIET TIMEOUT 90)
  string(TIMESTAMP t1 "%s")
  math(EXPR elapsed "${t1} - ${t0}")
  list(GET rcs 0 rc0)
  list(GET rcs 1 rc1)
endmacro()

# Each rank also trains one process on the whole batch and compares (--rtol: exit 1 beyond it).
run_two("train;${common};--rtol;1e-5" "train;${common};--rtol;1e-5")
if(NOT rc0 EQUAL 0 OR NOT rc1 EQUAL 0)
  message(FATAL_ERROR "2 ranks failed or trained another model than one process (${rcs}): ${log}")
endif()
string(REGEX MATCHALL "worker: world 2[^\n]*" lines "${log}")
message(STATUS "${lines}")

# Rank 1 kills itself at step 3: rank 0 must fail at once (its peer's sockets close).
set(kill --steps 200 --timeout 30 --fail-rank 1 --fail-step 3 --fail-mode kill --out ${WORK}/killed.txt)
run_two("train;${kill}" "train;${kill}")
if(rc0 EQUAL 0 OR NOT log MATCHES "rank 0 failed after [0-9.]+ s: data-parallel [a-z -]+ failed on rank 0 of 2")
  message(FATAL_ERROR "rank 0 did not fail with a message when rank 1 was killed (${rcs}, ${elapsed} s): ${log}")
endif()
if(elapsed GREATER 25)
  message(FATAL_ERROR "rank 0 took ${elapsed} s to notice that rank 1 was killed")
endif()
string(REGEX MATCH "rank 0 failed[^\n]*" line "${log}")
message(STATUS "killed rank 1 -> ${line}")

# Rank 1 stops answering for 5 s at step 3: rank 0 must give up after the 2 s timeout.
set(stall --steps 200 --timeout 2 --fail-rank 1 --fail-step 3 --fail-mode stall --stall 5 --out ${WORK}/stalled.txt)
run_two("train;${stall}" "train;${stall}")
string(REGEX MATCH "rank 0 failed after ([0-9.]+) s[^\n]*" line "${log}")
set(waited "${CMAKE_MATCH_1}")
if(rc0 EQUAL 0 OR NOT line MATCHES "timeout of 2 s")
  message(FATAL_ERROR "rank 0 did not fail naming the timeout when rank 1 stalled (${rcs}): ${log}")
endif()
if(waited GREATER 7)
  message(FATAL_ERROR "rank 0 waited ${waited} s for a stalled rank; the timeout is 2 s")
endif()
message(STATUS "stalled rank 1 -> ${line}")

# Bad launch variables: one line naming the variable.
execute_process(COMMAND ${CMAKE_COMMAND} -E env RANK=0 WORLD_SIZE=two ${WORKER} train --out ${WORK}/bad.txt
                RESULT_VARIABLE rc ERROR_VARIABLE log)
if(rc EQUAL 0 OR NOT log MATCHES "WORLD_SIZE is 'two'")
  message(FATAL_ERROR "a bad WORLD_SIZE was not reported (${rc}): ${log}")
endif()
file(REMOVE_RECURSE ${WORK})
