# The training tools data-parallel on localhost (checkpoints compared by the worker's compare):
#   1. vc3d-points train --nproc 2 trains the model of one process (same global batch and seed),
#      and vc3d-points experiment --nproc 2 trains it as its clean Chamfer run;
#   2. vc3d-nerf train --nproc 2 likewise, and a 2-rank run resumed with 1 and with 2 ranks
#      continues that run (a constant learning rate, so that stopping at step 2 and resuming to 3
#      is the run to 3);
# "the same model": |a - b| / |b| of every tensor within a tolerance. Adam turns float rounding
# in near-zero gradients into steps of the learning rate (and NeRF's occupancy thresholds into
# other samples), so 2 ranks differ from 1 as 2 threads differ from 1 thread: measured, points
# after 1 epoch (2 steps) 2.7e-4 against 3.0e-4 for threads (1e-3 here); NeRF after 40 steps
# 7.5e-4 for both, after 4 steps 2.7e-5, after 3 steps 3e-7 (bound 1e-5 here);
#   3. a rank killed mid-run (through the launch variables, as torchrun starts them) makes the
#      other exit non-zero with a message.
# -D BIN=<build>/bin -D SOURCE=<source dir> -D LEGO=<lego_400> -D WORK=...
file(REMOVE_RECURSE ${WORK})
file(MAKE_DIRECTORY ${WORK})
set(compare ${BIN}/vc3d_data_parallel_worker compare)

macro(run what)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc ERROR_VARIABLE log OUTPUT_QUIET TIMEOUT 240)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "${what} failed (${rc}): ${log}")
  endif()
endmacro()
macro(same what a b tol)
  execute_process(COMMAND ${compare} ${a} ${b} ${tol} ${ARGN} RESULT_VARIABLE differ ERROR_VARIABLE how)
  if(NOT differ EQUAL 0)
    message(FATAL_ERROR "${what}: ${how}")
  endif()
  string(STRIP "${how}" how)
  message(STATUS "${what}: ${how}")
endmacro()

# 1. Points: 2 cubes x 3 views for training, batches of 4, 1 epoch.
run("vc3d-cubes" ${BIN}/vc3d-cubes --output-dir ${WORK}/cubes --num-cubes 4 --set cubes.views_per_cube=3
    --set cubes.image_size=32 --set cubes.points_per_view=64)
set(points ${BIN}/vc3d-points train --config ${SOURCE}/configs/points.yaml --data ${WORK}/cubes
    --threads 1 --set split.train_cubes=2 --set split.eval_cubes=2 --set model.image_size=16
    --set model.channels=4 --set model.feature_dim=16 --set model.num_points=64
    --set train.epochs=1 --set train.batch_size=4 --set output.grid_views=2)
run("vc3d-points on 1 rank" ${points} --output-dir ${WORK}/points1)
run("vc3d-points --nproc 2" ${points} --nproc 2 --output-dir ${WORK}/points2)
same("vc3d-points, 2 ranks against 1" ${WORK}/points2/checkpoint.pt ${WORK}/points1/checkpoint.pt 1e-3 vc3d_optimizer)
# The experiment on 2 ranks: its clean Chamfer run is the single training above, and rank 0 alone
# writes the experiment's table.
list(TRANSFORM points REPLACE "^train$" "experiment" OUTPUT_VARIABLE experiment)
run("vc3d-points experiment --nproc 2" ${experiment} --set baseline.steps=2 --nproc 2 --output-dir ${WORK}/experiment2)
if(NOT EXISTS ${WORK}/experiment2/table.md)
  message(FATAL_ERROR "vc3d-points experiment --nproc 2 wrote no table.md")
endif()
same("vc3d-points experiment, clean_chamfer on 2 ranks against train on 1" ${WORK}/experiment2/clean_chamfer/checkpoint.pt
     ${WORK}/points1/checkpoint.pt 1e-3 vc3d_optimizer)

# 2. NeRF: the fast recipe at 24x24 with a small grid.
set(nerf ${BIN}/vc3d-nerf train --config ${SOURCE}/configs/nerf_lego_fast.yaml --data ${LEGO}
    --threads 1 --set "data.image_size=[24,24]" --set training.batch_size=64
    --set implicit_function.log2_table_size=10 --set implicit_function.max_resolution=32
    --set "implicit_function.aabb=[-1,-1,-1,1,1,1]" --set occupancy.resolution=16
    --set training.lr_schedule=step --set training.checkpoint_interval=1000
    --set training.n_val_views=0 --set training.log_interval=10 --dist-timeout 30)
run("vc3d-nerf on 1 rank" ${nerf} --set training.max_steps=3 --output-dir ${WORK}/nerf1)
run("vc3d-nerf --nproc 2" ${nerf} --set training.max_steps=3 --nproc 2 --output-dir ${WORK}/nerf2)
same("vc3d-nerf, 2 ranks against 1" ${WORK}/nerf2/weights.pt ${WORK}/nerf1/weights.pt 1e-5)
foreach(ranks 1 2)
  run("vc3d-nerf --nproc 2 to step 2" ${nerf} --set training.max_steps=2 --nproc 2 --output-dir ${WORK}/resume${ranks})
  run("vc3d-nerf --resume on ${ranks} ranks" ${nerf} --set training.max_steps=3 --nproc ${ranks} --resume
      --output-dir ${WORK}/resume${ranks})
  same("vc3d-nerf, 2 ranks to step 2 then ${ranks} to 3, against 1 rank" ${WORK}/resume${ranks}/weights.pt
       ${WORK}/nerf1/weights.pt 1e-5)
endforeach()

# 3. Rank 1 is killed after 8 s of a long run: rank 0 exits non-zero, naming itself.
string(RANDOM LENGTH 4 ALPHABET 0123456789 r)
math(EXPR port "30000 + ${r}")
set(env MASTER_ADDR=127.0.0.1 MASTER_PORT=${port} WORLD_SIZE=2)
execute_process(
  COMMAND ${CMAKE_COMMAND} -E env ${env} RANK=0 LOCAL_RANK=0 ${nerf} --set training.max_steps=100000 --output-dir ${WORK}/killed
  COMMAND ${CMAKE_COMMAND} -E env ${env} RANK=1 LOCAL_RANK=1 timeout -s KILL 8 ${nerf} --set training.max_steps=100000 --output-dir ${WORK}/killed
  RESULTS_VARIABLE rcs ERROR_VARIABLE log OUTPUT_QUIET TIMEOUT 120)
list(GET rcs 0 rc0)
if(rc0 EQUAL 0 OR NOT log MATCHES "data-parallel [^\n]* failed on rank 0 of 2")
  message(FATAL_ERROR "rank 0 did not fail with a message when rank 1 was killed (${rcs}): ${log}")
endif()
string(REGEX MATCH "vc3d-nerf: [^\n]*failed on rank 0 of 2[^\n]*" line "${log}")
message(STATUS "killed rank 1 -> exit ${rc0}: ${line}")
file(REMOVE_RECURSE ${WORK})
