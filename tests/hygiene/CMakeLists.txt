# Include hygiene of the checkout, and the same check on a fixture that breaks both rules.
add_test(NAME hygiene.includes
         COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -P
                 ${CMAKE_CURRENT_SOURCE_DIR}/check_includes.cmake)
add_test(NAME hygiene.includes_fixture_fails
         COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}/fixture -DSUFFIX=.in -P
                 ${CMAKE_CURRENT_SOURCE_DIR}/check_includes.cmake)
# Both offending lines must be named.
set_tests_properties(hygiene.includes_fixture_fails PROPERTIES
  PASS_REGULAR_EXPRESSION "heavy\\.h\\.in.*CGAL.*umbrella\\.cpp\\.in.*torch/torch\\.h")
