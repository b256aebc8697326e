// project.cpp: a project created then opened keeps its object, camera and
// controller; images listed sorted; a bad project file names its field.
#include "data/project.h"

#include "scratch_folder.h"
#include "util/errors.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

namespace hyperservo {
namespace {

namespace fs = std::filesystem;

using test_support::scratchFolder;

TEST(Project, CreateThenOpenKeepsObjectCameraAndController) {
  const fs::path dir = scratchFolder("hyperservo_project");
  CameraModel camera;
  camera.fx = 500;
  Project created = Project::create(dir.string(), ObjectModel::loadByNameOrPath("toy_horse"), camera);
  EXPECT_TRUE(fs::is_directory(dir / "images"));
  EXPECT_TRUE(fs::is_directory(dir / "runs"));
  created.controller = "hpn";
  created.controllerModel = "runs/controller/x/best.hsm";
  created.save();
  const Project opened = Project::open(dir.string());
  EXPECT_EQ(opened.object.name, "toy_horse");
  EXPECT_EQ(opened.object.size(), 4u);
  EXPECT_EQ(opened.camera.fx, 500);
  EXPECT_EQ(opened.controller, "hpn");
  EXPECT_EQ(opened.controllerModelPath(), (dir / "runs/controller/x/best.hsm").string());
  EXPECT_THROW(Project::create(dir.string(), opened.object, camera), InputError);
}

TEST(Project, ListsImagesSorted) {
  const fs::path dir = scratchFolder("hyperservo_project_images");
  Project p = Project::create(dir.string(), ObjectModel::loadByNameOrPath("apriltag"), CameraModel{});
  for (const char* name : {"b.png", "a.JPG", "notes.txt"}) std::ofstream(dir / "images" / name) << "x";
  const auto images = p.listImages();
  ASSERT_EQ(images.size(), 2u);
  EXPECT_EQ(images[0], "a.JPG");
  EXPECT_EQ(images[1], "b.png");
}

TEST(Project, BadProjectFileNamesTheField) {
  const fs::path dir = scratchFolder("hyperservo_project_bad");
  fs::create_directories(dir);
  EXPECT_THROW(Project::open(dir.string()), InputError);
  std::ofstream(dir / "project.json") << R"({"format": "hyperservo-project", "object": {"name": "x"}, "camera": {}})";
  try {
    Project::open(dir.string());
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("project.json"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace hyperservo
