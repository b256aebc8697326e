add_executable(eval_command_test eval_command_test.cpp)
target_link_libraries(eval_command_test PRIVATE hyperservo::core GTest::gtest hyperservo_strict_test_main)
target_compile_definitions(eval_command_test PRIVATE HYPERSERVO_BINARY="$<TARGET_FILE:hyperservo>"
  HYPERSERVO_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(eval_command_test hyperservo)
gtest_discover_tests(eval_command_test DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 180)

add_executable(train_command_test train_command_test.cpp)
target_link_libraries(train_command_test PRIVATE hyperservo::core GTest::gtest hyperservo_strict_test_main)
target_compile_definitions(train_command_test PRIVATE HYPERSERVO_BINARY="$<TARGET_FILE:hyperservo>"
  HYPERSERVO_RESOURCES="${PROJECT_SOURCE_DIR}/resources")
add_dependencies(train_command_test hyperservo)
gtest_discover_tests(train_command_test DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)

add_executable(gui_command_test gui_command_test.cpp)
target_link_libraries(gui_command_test PRIVATE hyperservo::core GTest::gtest hyperservo_strict_test_main)
target_compile_definitions(gui_command_test PRIVATE HYPERSERVO_BINARY="$<TARGET_FILE:hyperservo>")
add_dependencies(gui_command_test hyperservo)
# DISPLAY and QT_QPA_PLATFORM unset: the headless path must not need them.
gtest_discover_tests(gui_command_test DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 120
  ENVIRONMENT "DISPLAY=;QT_QPA_PLATFORM=;XDG_RUNTIME_DIR=/tmp")

# The commands as a user runs them, one test file per command source.
foreach(command_test render_command detect_command info_command camera_command)
  add_executable(${command_test}_test ${command_test}_test.cpp)
  # OpenCV writes and reads the tests' images and video.
  target_link_libraries(${command_test}_test PRIVATE hyperservo::core opencv_core opencv_imgcodecs opencv_videoio
    GTest::gtest hyperservo_strict_test_main)
  target_compile_definitions(${command_test}_test PRIVATE HYPERSERVO_BINARY="$<TARGET_FILE:hyperservo>"
    HYPERSERVO_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_dependencies(${command_test}_test hyperservo)
  gtest_discover_tests(${command_test}_test DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 180)
endforeach()

foreach(command_test robot_commands calibrate_command)
  add_executable(${command_test}_test ${command_test}_test.cpp)
  target_link_libraries(${command_test}_test PRIVATE hyperservo::core GTest::gtest hyperservo_strict_test_main)
  target_compile_definitions(${command_test}_test PRIVATE HYPERSERVO_BINARY="$<TARGET_FILE:hyperservo>")
  add_dependencies(${command_test}_test hyperservo)
  gtest_discover_tests(${command_test}_test DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 180)
endforeach()

# The workbench in a real window on an Xvfb the test starts, driven with XTest.
find_package(X11 REQUIRED)
add_executable(gui_window_test gui_window_test.cpp)
target_link_libraries(gui_window_test PRIVATE hyperservo::core X11::X11 X11::Xtst GTest::gtest hyperservo_strict_test_main)
target_compile_definitions(gui_window_test PRIVATE HYPERSERVO_BINARY="$<TARGET_FILE:hyperservo>")
add_dependencies(gui_window_test hyperservo)
# One process for the suite: its tests are the steps of one session, in order.
add_test(NAME gui_window_test COMMAND gui_window_test)
set_tests_properties(gui_window_test PROPERTIES TIMEOUT 400 ENVIRONMENT "DISPLAY=;QT_QPA_PLATFORM=")

add_executable(merge_command_test merge_command_test.cpp)
target_link_libraries(merge_command_test PRIVATE hyperservo::core GTest::gtest hyperservo_strict_test_main)
target_compile_definitions(merge_command_test PRIVATE HYPERSERVO_BINARY="$<TARGET_FILE:hyperservo>")
add_dependencies(merge_command_test hyperservo)
gtest_discover_tests(merge_command_test DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)

add_executable(command_line_test command_line_test.cpp)
target_link_libraries(command_line_test PRIVATE hyperservo_cli GTest::gtest hyperservo_strict_test_main)
target_compile_definitions(command_line_test PRIVATE HYPERSERVO_BINARY="$<TARGET_FILE:hyperservo>"
  HYPERSERVO_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(command_line_test hyperservo)
gtest_discover_tests(command_line_test DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 180)

add_executable(progress_test progress_test.cpp)
target_link_libraries(progress_test PRIVATE hyperservo_cli GTest::gtest hyperservo_strict_test_main)
gtest_discover_tests(progress_test DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 60)
