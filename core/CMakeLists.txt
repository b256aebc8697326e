add_library(hyperservo_core
  geometry/se3.cpp
  geometry/camera.cpp
  geometry/camera_files.cpp
  geometry/pnp.cpp
  scene/object_model.cpp
  scene/collision_scene.cpp
  scene/object_pose.cpp
  scene/keypoint_visibility.cpp
  control/controller.cpp
  control/pbvs.cpp
  control/ibvs.cpp
  control/pbvs_pnp.cpp
  data/annotations.cpp
  data/deeplabcut_csv.cpp
  data/project.cpp
  data/synthetic_dataset.cpp
  observe/observer.cpp
  observe/apriltag_observer.cpp
  observe/neural_observer.cpp
  observe/heatmap_decoding.cpp
  observe/observer_rules.cpp
  observe/observer_evaluation.cpp
  observe/desired_registration.cpp
  render/apriltag_family.cpp
  render/image.cpp
  render/scene.cpp
  render/renderer.cpp
  eval/protocol.cpp
  eval/episode_sampler.cpp
  eval/episode_runner.cpp
  eval/evaluation.cpp
  eval/episode_comparison.cpp
  eval/eval_merge.cpp
  eval/images_in_the_loop.cpp
  nn/architecture.cpp
  nn/model_file.cpp
  nn/neural_controller.cpp
  nn/torch_networks.cpp
  nn/observer_network.cpp
  nn/observer_spec.cpp
  nn/tensor_threads.cpp
  train/controller_trainer.cpp
  train/run_index.cpp
  train/observer_trainer.cpp
  train/observer_augmentation.cpp
  train/observer_loss.cpp
  train/e2e_trainer.cpp
  train/motion_labels.cpp
  robot/robot.cpp
  robot/ur5_kinematics.cpp
  robot/simulated_ur5.cpp
  robot/sim_robot.cpp
  robot/ur5_carrier.cpp
  robot/rtde_protocol.cpp
  robot/tcp_socket.cpp
  robot/ur_script.cpp
  robot/ur_emulator.cpp
  robot/ur_driver.cpp
  robot/ur_dashboard.cpp
  robot/camera_source.cpp
  robot/servo_loop.cpp
  robot/calibration.cpp
  util/allocator.cpp
  util/stage_clock.cpp
  util/shard.cpp
  util/json_io.cpp
  util/resources.cpp
  util/build_info.cpp
  util/seeded_random.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/build_info_generated.cpp
)
add_library(hyperservo::core ALIAS hyperservo_core)
# The version and git commit, refreshed at every build (util/build_info.h).
add_custom_target(hyperservo_build_info
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DVERSION=${PROJECT_VERSION}
          -DOUT=${CMAKE_CURRENT_BINARY_DIR}/build_info_generated.cpp -P ${PROJECT_SOURCE_DIR}/packaging/cmake/build_info.cmake
  BYPRODUCTS ${CMAKE_CURRENT_BINARY_DIR}/build_info_generated.cpp
  COMMENT "Recording the git commit")
add_dependencies(hyperservo_core hyperservo_build_info)
target_include_directories(hyperservo_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_features(hyperservo_core PUBLIC cxx_std_17)
target_compile_options(hyperservo_core PRIVATE -Wall -Wextra)
# Eigen and nlohmann types appear in core's headers; the rest stays private.
target_link_libraries(hyperservo_core
  PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json
  PRIVATE PkgConfig::BULLET PkgConfig::OSMESA PkgConfig::APRILTAG opencv_core opencv_calib3d opencv_imgproc opencv_imgcodecs opencv_videoio opencv_video opencv_aruco Threads::Threads ${TORCH_LIBRARIES})
set_source_files_properties(util/resources.cpp PROPERTIES COMPILE_DEFINITIONS
  "HYPERSERVO_RESOURCE_DIR_BUILD=\"${HYPERSERVO_RESOURCE_DIR_BUILD}\";HYPERSERVO_RESOURCE_DIR_INSTALL=\"${HYPERSERVO_RESOURCE_DIR_INSTALL}\"")
