# Configures, builds and runs tests/consumer/project against vc3d (cmake -P), either
#   - the build tree: -DVC3D_DIR=<build>, or
#   - an installed tree: -DVC3D_BUILD=<build> -DINSTALL_PREFIX=<empty folder to create>, which
#     runs `cmake --install <build> --prefix <prefix>` first and finds vc3d through
#     CMAKE_PREFIX_PATH=<prefix>; with -DPYTHON_EXECUTABLE=... -DPYTHON_DIR=<relative to the prefix>
#     it also imports the installed Python module with only <prefix>/<PYTHON_DIR> on PYTHONPATH
#     and checks that the module and the vc3d libraries it loads come from the prefix.
file(REMOVE_RECURSE ${CONSUMER_BINARY})
if(INSTALL_PREFIX)
  file(REMOVE_RECURSE ${INSTALL_PREFIX})
  execute_process(COMMAND ${CMAKE_COMMAND} --install ${VC3D_BUILD} --prefix ${INSTALL_PREFIX}
                  OUTPUT_QUIET RESULT_VARIABLE rc)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "consumer: cmake --install ${VC3D_BUILD} --prefix ${INSTALL_PREFIX} failed (${rc})")
  endif()
  set(find_vc3d -DCMAKE_PREFIX_PATH=${INSTALL_PREFIX})
  set(where "the install prefix ${INSTALL_PREFIX}")
else()
  set(find_vc3d -Dvc3d_DIR=${VC3D_DIR})
  set(where "-Dvc3d_DIR=${VC3D_DIR}")
endif()
execute_process(COMMAND ${CMAKE_COMMAND} -S ${CONSUMER_SOURCE} -B ${CONSUMER_BINARY}
                        ${find_vc3d} -DCMAKE_BUILD_TYPE=${BUILD_TYPE}
                RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "consumer: configuring against ${where} failed (${rc})")
endif()
execute_process(COMMAND ${CMAKE_COMMAND} --build ${CONSUMER_BINARY} -j 2 RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "consumer: build failed (${rc})")
endif()
execute_process(COMMAND ${CONSUMER_BINARY}/vc3d_consumer RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "consumer: vc3d_consumer exited with ${rc}")
endif()

# Installed tools find their recipes and shipped weights under <prefix>/share/vc3d: vc3d-nerf
# renders one frame from a folder outside the checkout, the recipe named by its file name alone.
if(INSTALL_PREFIX)
  if(NOT EXISTS ${INSTALL_PREFIX}/share/vc3d/configs/nerf_lego_fast.yaml)
    message(FATAL_ERROR "consumer: configs/ not installed under ${INSTALL_PREFIX}/share/vc3d")
  endif()
  set(run_dir ${CONSUMER_BINARY}/installed-nerf)
  file(MAKE_DIRECTORY ${run_dir})
  execute_process(COMMAND ${CMAKE_COMMAND} -E env --unset=VC3D_DATA_DIR --unset=VC3D_CONFIG_DIR
                          ${INSTALL_PREFIX}/bin/vc3d-nerf render --config nerf_lego_fast.yaml
                          --views 1 --output-dir ${run_dir}/out --threads 1
                  WORKING_DIRECTORY ${run_dir} RESULT_VARIABLE rc OUTPUT_QUIET ERROR_VARIABLE err)
  if(NOT rc EQUAL 0 OR NOT EXISTS ${run_dir}/out/render_nerf.gif)
    message(FATAL_ERROR "consumer: installed vc3d-nerf render --config nerf_lego_fast.yaml failed (${rc}): ${err}")
  endif()
endif()

if(INSTALL_PREFIX AND PYTHON_EXECUTABLE)
  set(check [=[
import os, sys, torch, vc3d
prefix = os.path.realpath(sys.argv[1])
assert os.path.realpath(vc3d.__file__).startswith(prefix + os.sep), vc3d.__file__
libs = {os.path.realpath(line.split()[-1]) for line in open("/proc/self/maps") if "libvc3d_" in line}
assert libs and all(lib.startswith(prefix + os.sep) for lib in libs), libs
d = vc3d.chamfer_distance(torch.zeros(1, 3, dtype=torch.float64), torch.tensor([[3.0, 4.0, 0.0]], dtype=torch.float64))
assert d.item() == 50.0, d
print("installed vc3d", vc3d.__version__, "from", os.path.dirname(vc3d.__file__))
]=])
  execute_process(COMMAND ${CMAKE_COMMAND} -E env --unset=LD_LIBRARY_PATH
                          PYTHONPATH=${INSTALL_PREFIX}/${PYTHON_DIR} PYTHONNOUSERSITE=1
                          ${PYTHON_EXECUTABLE} -c "${check}" ${INSTALL_PREFIX}
                  RESULT_VARIABLE rc)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "consumer: importing vc3d from ${INSTALL_PREFIX}/${PYTHON_DIR} failed (${rc})")
  endif()
endif()
