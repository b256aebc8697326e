# Qt widgets that adapt hyperservo::core for people; no servoing or training
# logic lives here. Built with QT_NO_KEYWORDS because LibTorch uses `slots`.
set(CMAKE_AUTOMOC ON)
add_library(hyperservo_widgets
  annotate_page.cpp
  annotation_canvas.cpp
  keypoint_image_view.cpp
  main_window.cpp
  new_project_dialog.cpp
  sample_project.cpp
  scene_view_3d.cpp
  robot_page.cpp
  servo_page.cpp
  time_series_chart.cpp
  train_page.cpp
)
add_library(hyperservo::widgets ALIAS hyperservo_widgets)
target_include_directories(hyperservo_widgets PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(hyperservo_widgets PUBLIC QT_NO_KEYWORDS)
target_compile_options(hyperservo_widgets PRIVATE -Wall -Wextra)
target_link_libraries(hyperservo_widgets
  PUBLIC hyperservo::core Qt6::Widgets Qt6::Charts
  PRIVATE Qt6::OpenGLWidgets Qt6::Concurrent)
