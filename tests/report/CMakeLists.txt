if(NOT TARGET vc3d_report_builder)
  return()
endif()
set(fixture_dir ${CMAKE_CURRENT_BINARY_DIR}/fixture)
vc3d_add_test_suite(vc3d_report_tests
  SOURCES main.cpp report_builder_test.cpp cluster_vertices_test.cpp
  LIBS vc3d_report_builder vc3d::geometry vc3d::rendering torch)
target_compile_definitions(vc3d_report_tests PRIVATE
  VC3D_REPORT_WEB_DIR="${PROJECT_BINARY_DIR}/report-web"
  VC3D_REPORT_FIXTURE_DIR="${fixture_dir}")
set_tests_properties(vc3d_report_tests PROPERTIES FIXTURES_SETUP report_fixture)

# The real-browser test: headless Chromium through playwright-core on the fixture report; its
# screenshots, one per section, are the test's artefacts in <build>/tests/report/screenshots.
find_program(VC3D_NODE node)
if(VC3D_NODE AND EXISTS /usr/bin/chromium)
  add_test(NAME report.browser
    COMMAND ${VC3D_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/browser_test.cjs
            ${PROJECT_BINARY_DIR}/report-web/node_modules/playwright-core
            ${fixture_dir}/report/index.html ${CMAKE_CURRENT_BINARY_DIR}/screenshots/fixture)
  set_tests_properties(report.browser PROPERTIES FIXTURES_REQUIRED report_fixture TIMEOUT 120)
else()
  message(WARNING "node or /usr/bin/chromium missing: the report's browser test is not registered "
                  "(make test installs Chromium)")
endif()

# The README's first command in its quick form: every demo step on its embedded default with a
# small budget, then the report, then the browser test on that report.
add_test(NAME demo.quick
  COMMAND ${CMAKE_COMMAND} -E env VC3D_DEMO_QUICK=1 VC3D_SHARED_DATA=${VC3D_SHARED_DATA_DIR}
          bash ${PROJECT_SOURCE_DIR}/scripts/demo.sh ${PROJECT_BINARY_DIR} ${PROJECT_BINARY_DIR}/demo-quick
  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(demo.quick PROPERTIES FIXTURES_SETUP demo_report TIMEOUT 1200 RUN_SERIAL TRUE)
if(VC3D_NODE AND EXISTS /usr/bin/chromium)
  add_test(NAME demo.browser
    COMMAND ${VC3D_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/browser_test.cjs
            ${PROJECT_BINARY_DIR}/report-web/node_modules/playwright-core
            ${PROJECT_BINARY_DIR}/demo-quick/report/index.html ${CMAKE_CURRENT_BINARY_DIR}/screenshots/demo)
  set_tests_properties(demo.browser PROPERTIES FIXTURES_REQUIRED demo_report TIMEOUT 180)
endif()

# The demo's lego orbit against the course's render_nerf.gif (its Problem 1 table row, mean PSNR
# over the paired frames): the course's orbit (radius 4) scores about 20 dB, radius 3 about 14 dB.
if(EXISTS ${VC3D_SHARED_DATA_DIR}/reference/3dvc_hw2/ta_images/render_nerf.gif)
  add_test(NAME demo.nerf_gif_matches_course
    COMMAND ${CMAKE_COMMAND} -DREPORT=${PROJECT_BINARY_DIR}/demo-quick/report/report.md -DPICTURE=render_nerf.gif
            -DMIN_PSNR=18 -P ${CMAKE_CURRENT_SOURCE_DIR}/check_psnr.cmake)
  set_tests_properties(demo.nerf_gif_matches_course PROPERTIES FIXTURES_REQUIRED demo_report)
endif()
