# vc3d-report: the HTML report. Its browser libraries (three.js, Chart.js) come from the npm
# registry at build time (npm ci against web/package-lock.json) and are inlined into the page.
foreach(dependency vc3d::geometry vc3d::rendering vc3d::learning)
  if(NOT TARGET ${dependency})
    message(STATUS "vc3d-report needs ${dependency}; not built")
    return()
  endif()
endforeach()
find_package(nlohmann_json 3 REQUIRED)
find_library(VC3D_CMARK_GFM cmark-gfm REQUIRED)
find_library(VC3D_CMARK_GFM_EXTENSIONS cmark-gfm-extensions REQUIRED)
find_program(VC3D_NPM npm REQUIRED)

set(web_src ${CMAKE_CURRENT_SOURCE_DIR}/web)
set(web_out ${PROJECT_BINARY_DIR}/report-web)
set(web_files ${web_out}/three.min.js ${web_out}/OrbitControls.js ${web_out}/chart.umd.js
              ${web_out}/report.js ${web_out}/report.css)
add_custom_command(
  OUTPUT ${web_out}/node_modules/.package-lock.json
  COMMAND ${CMAKE_COMMAND} -E make_directory ${web_out}
  COMMAND ${CMAKE_COMMAND} -E copy ${web_src}/package.json ${web_src}/package-lock.json ${web_out}
  COMMAND ${VC3D_NPM} ci --no-audit --no-fund --loglevel=error --prefix ${web_out}
  DEPENDS ${web_src}/package.json ${web_src}/package-lock.json
  COMMENT "Installing the report's browser libraries from the npm registry")
add_custom_command(
  OUTPUT ${web_files}
  COMMAND ${CMAKE_COMMAND} -E copy ${web_out}/node_modules/three/build/three.min.js ${web_out}/three.min.js
  COMMAND ${CMAKE_COMMAND} -E copy ${web_out}/node_modules/three/examples/js/controls/OrbitControls.js ${web_out}/OrbitControls.js
  COMMAND ${CMAKE_COMMAND} -E copy ${web_out}/node_modules/chart.js/dist/chart.umd.js ${web_out}/chart.umd.js
  COMMAND ${CMAKE_COMMAND} -E copy ${web_src}/report.js ${web_src}/report.css ${web_out}
  DEPENDS ${web_out}/node_modules/.package-lock.json ${web_src}/report.js ${web_src}/report.css)
add_custom_target(vc3d_report_web ALL DEPENDS ${web_files})

add_library(vc3d_report_builder STATIC report_builder.cpp report_page.cpp problems.cpp cluster_vertices.cpp theory.cpp)
target_include_directories(vc3d_report_builder PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(vc3d_report_builder
  PUBLIC vc3d::common
  PRIVATE vc3d::geometry vc3d::rendering vc3d::learning nlohmann_json::nlohmann_json
          ${VC3D_CMARK_GFM_EXTENSIONS} ${VC3D_CMARK_GFM})
vc3d_set_warnings(vc3d_report_builder)
add_dependencies(vc3d_report_builder vc3d_report_web)

vc3d_add_tool(vc3d-report SOURCES vc3d_report.cpp LIBS vc3d_report_builder)
target_compile_definitions(vc3d-report PRIVATE VC3D_REPORT_WEB_DIR="${web_out}"
  VC3D_REFERENCE_IMAGES_DIR="${VC3D_SHARED_DATA_DIR}/reference/3dvc_hw2/ta_images")
install(FILES ${web_files} DESTINATION ${CMAKE_INSTALL_DATADIR}/vc3d/web)
