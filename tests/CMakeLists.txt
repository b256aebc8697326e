find_package(GTest REQUIRED)
include(GoogleTest)
# Helpers shared by the suites (scratch folders).
include_directories(${CMAKE_CURRENT_SOURCE_DIR}/support)
add_subdirectory(core)
add_subdirectory(app)
add_subdirectory(widgets)
