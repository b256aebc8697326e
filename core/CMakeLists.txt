# hyperservo::core, one static library per folder. A folder's USES list names
# the only folders its sources may include, lowest first (DESIGN §1); each
# library sees core through a view that holds just those folders, so an
# include that climbs a layer fails to compile.
set(HYPERSERVO_LAYER_VIEWS ${CMAKE_CURRENT_BINARY_DIR}/layer_views)

function(hyperservo_core_layer folder)
  cmake_parse_arguments(LAYER "" "" "SOURCES;USES;PRIVATE_LINK" ${ARGN})
  set(target hyperservo_${folder})
  add_library(${target} STATIC ${LAYER_SOURCES})
  set(view ${HYPERSERVO_LAYER_VIEWS}/${folder})
  file(REMOVE_RECURSE ${view})
  file(MAKE_DIRECTORY ${view})
  foreach(visible ${folder} ${LAYER_USES})
    file(CREATE_LINK ${CMAKE_CURRENT_SOURCE_DIR}/${visible} ${view}/${visible} SYMBOLIC)
  endforeach()
  target_include_directories(${target} PUBLIC $<BUILD_INTERFACE:${view}>)
  target_compile_features(${target} PUBLIC cxx_std_17)
  target_compile_options(${target} PRIVATE -Wall -Wextra)
  # Eigen and nlohmann types appear in every layer's headers; the rest stays private.
  target_link_libraries(${target} PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json PRIVATE ${LAYER_PRIVATE_LINK})
  foreach(used ${LAYER_USES})
    target_link_libraries(${target} PUBLIC hyperservo_${used})
  endforeach()
endfunction()

hyperservo_core_layer(util
  SOURCES util/allocator.cpp util/stage_clock.cpp util/shard.cpp util/json_io.cpp util/resources.cpp
          util/build_info.cpp util/seeded_random.cpp util/warnings.cpp util/worker_pool.cpp
          ${CMAKE_CURRENT_BINARY_DIR}/build_info_generated.cpp
  PRIVATE_LINK Threads::Threads)
hyperservo_core_layer(geometry
  SOURCES geometry/se3.cpp geometry/camera.cpp geometry/camera_files.cpp geometry/pnp.cpp
  USES util
  PRIVATE_LINK opencv_core opencv_calib3d)
hyperservo_core_layer(scene
  SOURCES scene/object_model.cpp scene/collision_scene.cpp scene/object_pose.cpp scene/keypoint_visibility.cpp
          scene/protocol.cpp scene/episode_sampler.cpp scene/procedural_object.cpp
  USES util geometry
  PRIVATE_LINK PkgConfig::BULLET)
hyperservo_core_layer(control
  SOURCES control/controller.cpp control/pbvs.cpp control/ibvs.cpp control/pbvs_pnp.cpp
  USES util geometry scene)
hyperservo_core_layer(nn
  SOURCES nn/architecture.cpp nn/model_file.cpp nn/neural_controller.cpp nn/torch_networks.cpp
          nn/observer_network.cpp nn/observer_spec.cpp nn/keypoint_autoencoder.cpp nn/module_tensors.cpp nn/tensor_threads.cpp
  USES util geometry scene control
  PRIVATE_LINK Threads::Threads ${TORCH_LIBRARIES})
hyperservo_core_layer(render
  SOURCES render/apriltag_family.cpp render/image.cpp render/scene_kind.cpp render/scene.cpp render/renderer.cpp
  USES util geometry scene
  PRIVATE_LINK PkgConfig::OSMESA PkgConfig::APRILTAG opencv_core opencv_imgproc opencv_imgcodecs Threads::Threads)
hyperservo_core_layer(data
  SOURCES data/annotations.cpp data/deeplabcut_csv.cpp data/project.cpp data/synthetic_dataset.cpp
  USES util geometry scene render
  PRIVATE_LINK opencv_core opencv_imgcodecs)
hyperservo_core_layer(observe
  SOURCES observe/observer.cpp observe/apriltag_observer.cpp observe/neural_observer.cpp
          observe/heatmap_decoding.cpp observe/observer_rules.cpp observe/observer_evaluation.cpp
          observe/desired_registration.cpp observe/unsupervised_observer.cpp
  USES util geometry scene control nn render data
  PRIVATE_LINK PkgConfig::APRILTAG opencv_core opencv_imgproc opencv_video ${TORCH_LIBRARIES})
hyperservo_core_layer(robot
  SOURCES robot/robot.cpp robot/ur5_kinematics.cpp robot/simulated_ur5.cpp robot/sim_robot.cpp
          robot/ur5_carrier.cpp robot/rtde_protocol.cpp robot/tcp_socket.cpp robot/ur_script.cpp
          robot/ur_emulator.cpp robot/ur_driver.cpp robot/ur_dashboard.cpp robot/camera_source.cpp
          robot/servo_loop.cpp robot/calibration.cpp robot/robot_factory.cpp
  USES util geometry scene control nn render data observe
  PRIVATE_LINK opencv_core opencv_calib3d opencv_imgproc opencv_imgcodecs opencv_videoio opencv_aruco Threads::Threads)
hyperservo_core_layer(eval
  SOURCES eval/episode_runner.cpp eval/evaluation.cpp eval/episode_comparison.cpp eval/eval_merge.cpp
          eval/procedural_evaluation.cpp
          eval/images_in_the_loop.cpp
  USES util geometry scene control nn render data observe robot
  PRIVATE_LINK opencv_core opencv_imgproc Threads::Threads)
hyperservo_core_layer(train
  SOURCES train/controller_trainer.cpp train/run_index.cpp train/observer_trainer.cpp
          train/observer_augmentation.cpp train/observer_loss.cpp train/e2e_trainer.cpp train/motion_labels.cpp
          train/unsupervised_observer_trainer.cpp
  USES util geometry scene control nn render data observe robot eval
  PRIVATE_LINK opencv_core opencv_imgproc opencv_imgcodecs Threads::Threads ${TORCH_LIBRARIES})

add_library(hyperservo_core INTERFACE)
target_link_libraries(hyperservo_core INTERFACE hyperservo_train)
# Front ends (widgets, app, tests, benches) see all of core from its root.
target_include_directories(hyperservo_core INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})
add_library(hyperservo::core ALIAS hyperservo_core)

# The version and git commit, refreshed at every build (util/build_info.h).
add_custom_target(hyperservo_build_info
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DVERSION=${PROJECT_VERSION}
          -DOUT=${CMAKE_CURRENT_BINARY_DIR}/build_info_generated.cpp -P ${PROJECT_SOURCE_DIR}/packaging/cmake/build_info.cmake
  BYPRODUCTS ${CMAKE_CURRENT_BINARY_DIR}/build_info_generated.cpp
  COMMENT "Recording the git commit")
add_dependencies(hyperservo_util hyperservo_build_info)
set_source_files_properties(util/resources.cpp PROPERTIES COMPILE_DEFINITIONS
  "HYPERSERVO_RESOURCE_DIR_BUILD=\"${HYPERSERVO_RESOURCE_DIR_BUILD}\";HYPERSERVO_RESOURCE_DIR_INSTALL=\"${HYPERSERVO_RESOURCE_DIR_INSTALL}\"")
