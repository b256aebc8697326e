# One GoogleTest executable per source file, mirroring core/.
function(hyperservo_core_test name source)
  add_executable(${name} ${source} ${ARGN})
  target_link_libraries(${name} PRIVATE hyperservo::core GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    HYPERSERVO_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/data")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 120)
endfunction()

hyperservo_core_test(se3_test geometry/se3_test.cpp)
hyperservo_core_test(camera_test geometry/camera_test.cpp)
hyperservo_core_test(object_model_test scene/object_model_test.cpp)
hyperservo_core_test(collision_scene_test scene/collision_scene_test.cpp)
hyperservo_core_test(controller_test control/controller_test.cpp)
hyperservo_core_test(protocol_test eval/protocol_test.cpp)
hyperservo_core_test(episode_sampler_test eval/episode_sampler_test.cpp)
hyperservo_core_test(episode_runner_test eval/episode_runner_test.cpp)
hyperservo_core_test(evaluation_test eval/evaluation_test.cpp)
hyperservo_core_test(json_io_test util/json_io_test.cpp)
hyperservo_core_test(annotations_test data/annotations_test.cpp)
hyperservo_core_test(project_test data/project_test.cpp)
hyperservo_core_test(renderer_test render/renderer_test.cpp)
# It checks which OSMesa context is current on its own thread.
target_link_libraries(renderer_test PRIVATE PkgConfig::OSMESA)
hyperservo_core_test(desired_registration_test observe/desired_registration_test.cpp)

# ViSP 3.5's vpServo is an independent implementation of IBVS and PBVS: the
# oracle for our control laws.
find_package(VISP REQUIRED COMPONENTS visp_core visp_vs visp_visual_features)
hyperservo_core_test(visp_oracle_test control/visp_oracle_test.cpp)
target_include_directories(visp_oracle_test SYSTEM PRIVATE ${VISP_INCLUDE_DIRS})
target_link_libraries(visp_oracle_test PRIVATE ${VISP_LIBRARIES})

hyperservo_core_test(architecture_test nn/architecture_test.cpp)
hyperservo_core_test(model_file_test nn/model_file_test.cpp)
# These include LibTorch headers.
hyperservo_core_test(torch_networks_test nn/torch_networks_test.cpp)
target_link_libraries(torch_networks_test PRIVATE ${TORCH_LIBRARIES})
hyperservo_core_test(controller_trainer_test train/controller_trainer_test.cpp)
hyperservo_core_test(observer_network_test nn/observer_network_test.cpp)
target_link_libraries(observer_network_test PRIVATE ${TORCH_LIBRARIES})
target_compile_definitions(observer_network_test PRIVATE HYPERSERVO_RESOURCES="${PROJECT_SOURCE_DIR}/resources")

# Robots: kinematics, the safety layer, RTDE, the driver against the emulator.
hyperservo_core_test(ur5_kinematics_test robot/ur5_kinematics_test.cpp)
hyperservo_core_test(robot_test robot/robot_test.cpp)
hyperservo_core_test(rtde_protocol_test robot/rtde_protocol_test.cpp ${PROJECT_SOURCE_DIR}/tests/fuzz/rtde_fuzz_target.cpp)
hyperservo_core_test(ur_driver_test robot/ur_driver_test.cpp)
hyperservo_core_test(ur_dashboard_test robot/ur_dashboard_test.cpp)
hyperservo_core_test(servo_loop_test robot/servo_loop_test.cpp)
hyperservo_core_test(calibration_test robot/calibration_test.cpp)
target_link_libraries(calibration_test PRIVATE opencv_core opencv_imgproc opencv_imgcodecs)
hyperservo_core_test(camera_source_test robot/camera_source_test.cpp)
target_link_libraries(camera_source_test PRIVATE opencv_core opencv_imgcodecs opencv_videoio)
hyperservo_core_test(observer_augmentation_test train/observer_augmentation_test.cpp)
target_link_libraries(observer_augmentation_test PRIVATE opencv_core opencv_imgproc)
hyperservo_core_test(motion_labels_test train/motion_labels_test.cpp)
hyperservo_core_test(e2e_trainer_test train/e2e_trainer_test.cpp)
target_compile_definitions(e2e_trainer_test PRIVATE HYPERSERVO_RESOURCES="${PROJECT_SOURCE_DIR}/resources")
