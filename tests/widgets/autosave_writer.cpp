// Helper of autosave_kill_test: labels images through the Annotate page as
// fast as it can, forever, until it is killed.

#include "annotate_page.h"
#include "data/project.h"

#include <QApplication>

#include <cstdio>

int main(int argc, char** argv) {
  if (argc != 2) return 2;
  qputenv("QT_QPA_PLATFORM", "offscreen");
  QApplication app(argc, argv);
  hyperservo::AnnotatePage page;
  page.setProject(hyperservo::Project::open(argv[1]));
  std::puts("ready");
  std::fflush(stdout);
  const int images = page.annotations().size();
  for (long i = 0;; ++i) {
    const int image = static_cast<int>(i % images);
    const int keypoint = static_cast<int>((i / images) % page.annotations().keypointCount());
    page.edit(image, keypoint, {double(i % 640), double(i % 480), hyperservo::Visibility::Visible}, "edit");
  }
}
