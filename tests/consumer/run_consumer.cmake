# Configures, builds and runs tests/consumer/project against the vc3d build tree (cmake -P).
file(REMOVE_RECURSE ${CONSUMER_BINARY})
execute_process(COMMAND ${CMAKE_COMMAND} -S ${CONSUMER_SOURCE} -B ${CONSUMER_BINARY}
                        -Dvc3d_DIR=${VC3D_DIR} -DCMAKE_BUILD_TYPE=${BUILD_TYPE}
                RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "consumer: configuring with -Dvc3d_DIR=${VC3D_DIR} failed (${rc})")
endif()
execute_process(COMMAND ${CMAKE_COMMAND} --build ${CONSUMER_BINARY} -j 2 RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "consumer: build failed (${rc})")
endif()
execute_process(COMMAND ${CONSUMER_BINARY}/vc3d_consumer RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "consumer: vc3d_consumer exited with ${rc}")
endif()
