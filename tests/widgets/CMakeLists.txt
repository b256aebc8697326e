find_package(Qt6 REQUIRED COMPONENTS Test)
set(CMAKE_AUTOMOC ON)

# One QtTest executable per widget, run offscreen (no display needed).
function(hyperservo_widget_test name)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE hyperservo::widgets Qt6::Test)
  add_test(NAME ${name} COMMAND ${name})
  set_tests_properties(${name} PROPERTIES ENVIRONMENT "QT_QPA_PLATFORM=offscreen;XDG_RUNTIME_DIR=/tmp" TIMEOUT 180)
endfunction()

hyperservo_widget_test(keypoint_image_view_test)
hyperservo_widget_test(annotate_page_test)
target_compile_definitions(annotate_page_test PRIVATE HYPERSERVO_RESOURCES="${PROJECT_SOURCE_DIR}/resources")
hyperservo_widget_test(servo_page_test)
hyperservo_widget_test(train_page_test)
hyperservo_widget_test(robot_page_test)
target_compile_definitions(train_page_test PRIVATE HYPERSERVO_BINARY="$<TARGET_FILE:hyperservo>"
  HYPERSERVO_RESOURCES="${PROJECT_SOURCE_DIR}/resources")
add_dependencies(train_page_test hyperservo)

add_executable(autosave_writer autosave_writer.cpp)
target_link_libraries(autosave_writer PRIVATE hyperservo::widgets)
hyperservo_widget_test(autosave_kill_test)
target_compile_definitions(autosave_kill_test PRIVATE AUTOSAVE_WRITER="$<TARGET_FILE:autosave_writer>")
add_dependencies(autosave_kill_test autosave_writer)
