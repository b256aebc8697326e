find_package(GTest REQUIRED)
include(GoogleTest)
# Helpers shared by the suites (scratch folders).
include_directories(${CMAKE_CURRENT_SOURCE_DIR}/support)
# Every GoogleTest suite's main: a test during which core warns fails.
add_library(hyperservo_strict_test_main STATIC support/strict_test_main.cpp)
target_link_libraries(hyperservo_strict_test_main PUBLIC hyperservo::core GTest::gtest)
add_subdirectory(core)
add_subdirectory(app)
add_subdirectory(widgets)

# tools/python/hyperservo_model.py, with the Python that has numpy: Debian's
# own (python3-numpy) before any other on the PATH.
find_program(HYPERSERVO_PYTHON3 python3 PATHS /usr/bin NO_DEFAULT_PATH)
find_program(HYPERSERVO_PYTHON3 python3)
add_test(NAME hyperservo_model_py COMMAND ${HYPERSERVO_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/tools/hyperservo_model_test.py)
set_tests_properties(hyperservo_model_py PROPERTIES TIMEOUT 180
  ENVIRONMENT "HYPERSERVO_SOURCE_DIR=${PROJECT_SOURCE_DIR};HYPERSERVO_BINARY=$<TARGET_FILE:hyperservo>")

# The house style (.clang-format) on every source.
find_program(HYPERSERVO_CLANG_FORMAT NAMES clang-format clang-format-14)
if(HYPERSERVO_CLANG_FORMAT)
  add_test(NAME source_format COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tools/format_check.sh ${PROJECT_SOURCE_DIR})
  set_tests_properties(source_format PROPERTIES ENVIRONMENT "CLANG_FORMAT=${HYPERSERVO_CLANG_FORMAT}")
else()
  message(WARNING "clang-format not found: the source_format test is skipped (packaging/install-deps.sh installs it)")
endif()

# Core's layers: a folder sees the folders it uses and no higher one (core/CMakeLists.txt).
add_test(NAME core_layers_reject_a_climbing_include
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tools/layer_check.sh ${CMAKE_CXX_COMPILER} ${PROJECT_BINARY_DIR}/core/layer_views)

# Names in core say what they hold: two characters or more outside loops (.clang-tidy).
find_program(HYPERSERVO_CLANG_TIDY NAMES clang-tidy clang-tidy-14)
if(HYPERSERVO_CLANG_TIDY)
  add_test(NAME core_names_say_what_they_hold
    COMMAND ${HYPERSERVO_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/tools/name_length_check.py ${HYPERSERVO_CLANG_TIDY}
            ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR})
  set_tests_properties(core_names_say_what_they_hold PROPERTIES TIMEOUT 1200)
else()
  message(WARNING "clang-tidy not found: the core_names_say_what_they_hold test is skipped (packaging/install-deps.sh installs it)")
endif()

# No function in core longer than a screen (DESIGN §1).
add_test(NAME core_functions_fit_a_screen
  COMMAND ${HYPERSERVO_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/tools/function_length_check.py ${PROJECT_SOURCE_DIR}/core 120)
