# libFuzzer targets for vc3d's readers (configured only with -DVC3D_FUZZ=ON and clang; see
# `make fuzz`). The whole build is then compiled with -fsanitize=fuzzer-no-link,address,undefined
# (set by the Makefile), so the readers are instrumented; libtorch, OpenCV and the other system
# libraries are not. Each target also gets a 30-second CTest smoke run on its seed corpus.
find_package(yaml-cpp REQUIRED)
set(VC3D_FUZZ_SECONDS 30 CACHE STRING "Seconds of each fuzz target's CTest smoke run")
set(VC3D_FUZZ_ENV "ASAN_OPTIONS=detect_leaks=1:detect_container_overflow=0:abort_on_error=1"
                  "UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1:suppressions=${PROJECT_SOURCE_DIR}/tests/sanitize/ubsan.supp")

# vc3d_add_fuzzer(<name> LIBS ...): executable fuzz_<name> from fuzz_<name>.cpp, corpus
# corpus/<name>/ (read only; new units go to the build tree), CTest entry fuzz.<name>.
function(vc3d_add_fuzzer name)
  cmake_parse_arguments(ARG "" "" "LIBS" ${ARGN})
  add_executable(fuzz_${name} fuzz_${name}.cpp)
  target_include_directories(fuzz_${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(fuzz_${name} PRIVATE ${ARG_LIBS})
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  vc3d_set_warnings(fuzz_${name})
  set(work ${CMAKE_CURRENT_BINARY_DIR}/corpus/${name})
  file(MAKE_DIRECTORY ${work})
  add_test(NAME fuzz.${name}
    COMMAND fuzz_${name} -max_total_time=${VC3D_FUZZ_SECONDS} -timeout=10 -rss_limit_mb=4096
            -print_final_stats=1 ${work} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
  set_tests_properties(fuzz.${name} PROPERTIES ENVIRONMENT "${VC3D_FUZZ_ENV}"
    TIMEOUT 600 LABELS fuzz)
endfunction()

vc3d_add_fuzzer(ply LIBS vc3d::geometry)
vc3d_add_fuzzer(points LIBS vc3d::geometry)
vc3d_add_fuzzer(blender LIBS vc3d::rendering)
vc3d_add_fuzzer(config LIBS vc3d_tool_support)
vc3d_add_fuzzer(checkpoint LIBS vc3d::rendering)
vc3d_add_fuzzer(cube_meta LIBS vc3d::learning)
vc3d_add_fuzzer(npy LIBS vc3d::rendering)
