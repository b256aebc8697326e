set(CMAKE_AUTOMOC ON)
add_executable(hyperservo
  main.cpp
  cli_args.cpp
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
)
target_link_libraries(hyperservo PRIVATE hyperservo::core hyperservo::widgets)
target_compile_options(hyperservo PRIVATE -Wall -Wextra)
install(TARGETS hyperservo RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
