find_package(GTest REQUIRED)
include(GoogleTest)
# Helpers shared by the suites (scratch folders).
include_directories(${CMAKE_CURRENT_SOURCE_DIR}/support)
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
