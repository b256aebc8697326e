#pragma once
// Camera intrinsics in the formats other tools write: OpenCV's FileStorage
// (YAML or XML, as calibrateCamera's samples write it), ROS camera_info YAML
// (camera_calibration, camera_info_manager) and ViSP's vpXmlParserCamera XML,
// besides our own JSON. CameraModel::load reads any of them.
//
//   CameraModel c = loadCameraFile("head_camera.yaml");      // ROS or OpenCV, by content
//   saveCameraFile(c, "camera.xml", CameraFormat::Visp);

#include "geometry/camera.h"

#include <string>
#include <vector>

namespace hyperservo {

enum class CameraFormat { Json, OpenCvYaml, OpenCvXml, Ros, Visp };

// "json", "opencv-yaml", "opencv-xml", "ros", "visp"; nullopt for other text.
std::optional<CameraFormat> parseCameraFormat(const std::string& text);
std::string cameraFormatName(CameraFormat format);
// From the file's name and first bytes: .json; .yaml/.yml (OpenCV when it
// starts with %YAML, else ROS); .xml (OpenCV with <opencv_storage>, else ViSP).
CameraFormat detectCameraFormat(const std::string& path, const std::string& text);

// The format a file to write asks for by its name: .json ours, .yml OpenCV
// YAML, .yaml ROS camera_info, .xml OpenCV XML; nullopt for other names.
std::optional<CameraFormat> cameraFormatForOutput(const std::string& path);

// Throws InputError naming the file and the field.
CameraModel loadCameraFile(const std::string& path);
// Atomic. What the format cannot hold is returned as one line each (ViSP's
// XML has one radial distortion coefficient: k2, p1, p2 and k3 are dropped).
std::vector<std::string> saveCameraFile(const CameraModel& camera, const std::string& path, CameraFormat format);

}  // namespace hyperservo
