set(CMAKE_AUTOMOC ON)
# The commands as a library, so that tests can walk the parser's declarations.
add_library(hyperservo_cli STATIC
  command_line.cpp
  episode_flags.cpp
  progress.cpp
  eval_command.cpp
  train_command.cpp
  info_command.cpp
  bench_command.cpp
  gui_command.cpp
  ui_probe.cpp
  render_command.cpp
  merge_command.cpp
  detect_command.cpp
  robot_commands.cpp
  calibrate_command.cpp
  camera_command.cpp
)
target_include_directories(hyperservo_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(hyperservo_cli PUBLIC hyperservo::core hyperservo::widgets)
target_compile_options(hyperservo_cli PRIVATE -Wall -Wextra)
add_executable(hyperservo main.cpp)
target_link_libraries(hyperservo PRIVATE hyperservo_cli)
target_compile_options(hyperservo PRIVATE -Wall -Wextra)
install(TARGETS hyperservo RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
