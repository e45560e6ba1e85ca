vc3d_add_test_suite(vc3d_common_tests
  SOURCES main.cpp atomic_file_test.cpp config_test.cpp tool_main_test.cpp zip_archive_check_test.cpp
          memory_budget_test.cpp check_test.cpp
  LIBS vc3d::common vc3d_tool_support)
