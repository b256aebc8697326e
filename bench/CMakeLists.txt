# Benchmarks: figures for the README, never timed tests.
add_executable(robot_bench robot_bench.cpp)
target_link_libraries(robot_bench PRIVATE hyperservo::core)
add_executable(render_bench render_bench.cpp)
target_link_libraries(render_bench PRIVATE hyperservo::core)
add_executable(observer_bench observer_bench.cpp)
target_link_libraries(observer_bench PRIVATE hyperservo::core ${TORCH_LIBRARIES})
