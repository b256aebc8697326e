#include "render/renderer.h"

#include "util/errors.h"
#include "util/seeded_random.h"
#include "util/stage_clock.h"

#define GL_GLEXT_PROTOTYPES
#include <GL/gl.h>
#include <GL/osmesa.h>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <condition_variable>
#include <exception>
#include <functional>
#include <limits>
#include <mutex>
#include <stdexcept>
#include <thread>
#include <vector>

namespace hyperservo {

namespace {
constexpr int kNoiseMargin = 64;
constexpr double kNear = 0.005, kFar = 5.0;  // clipping planes, metres

// Runs each task on a thread of its own and waits for it. OSMesa and Qt's GLX
// share Mesa's per-thread current context (one libglapi), so an OSMesa context
// made current on a thread that draws Qt's GL widgets takes over their frames
// (GLX believes its own context is still current and skips rebinding it).
// Every OSMesa call therefore runs here, on a thread no other GL API uses.
class ContextThread {
 public:
  ContextThread() : thread_([this] { serve(); }) {}
  ~ContextThread() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      quit_ = true;
    }
    wake_.notify_all();
    thread_.join();
  }
  ContextThread(const ContextThread&) = delete;
  ContextThread& operator=(const ContextThread&) = delete;

  // Rethrows what the task threw.
  void run(const std::function<void()>& task) {
    std::lock_guard<std::mutex> caller(callMutex_);  // one task at a time
    std::exception_ptr error;
    std::unique_lock<std::mutex> lock(mutex_);
    task_ = [&] {
      try {
        task();
      } catch (...) {
        error = std::current_exception();
      }
    };
    wake_.notify_all();
    done_.wait(lock, [this] { return !task_; });
    lock.unlock();
    if (error) std::rethrow_exception(error);
  }

 private:
  void serve() {
    std::unique_lock<std::mutex> lock(mutex_);
    for (;;) {
      wake_.wait(lock, [this] { return quit_ || task_; });
      if (task_) {
        task_();
        task_ = nullptr;
        done_.notify_all();
      } else if (quit_) {
        return;
      }
    }
  }

  std::mutex callMutex_, mutex_;
  std::condition_variable wake_, done_;
  std::function<void()> task_;
  bool quit_ = false;
  std::thread thread_;  // last: starts once the rest is built
};

}  // namespace

struct Renderer::Context {
  OSMesaContext osmesa = nullptr;
  std::vector<std::uint8_t> buffer;  // RGBA, rows bottom to top
  int width = 0, height = 0;
  std::vector<GLuint> textures;
  std::vector<GLuint> lists;  // one display list per mesh
  std::vector<int> decalLayers;
  // Sensor noise of the scene as its positive and negative parts (8-bit, so
  // adding them saturates in one SIMD pass), kNoiseMargin larger than the image.
  cv::Mat noiseUp, noiseDown;
  std::uint64_t frame = 0;
  GLint depthBits = 24;
  ContextThread gl;  // every OSMesa and GL call runs on it

  ~Context() {
    if (!osmesa) return;
    gl.run([this] {
      OSMesaMakeCurrent(osmesa, buffer.data(), GL_UNSIGNED_BYTE, width, height);
      if (!textures.empty()) glDeleteTextures(static_cast<GLsizei>(textures.size()), textures.data());
      for (GLuint l : lists) glDeleteLists(l, 1);
      OSMesaMakeCurrent(nullptr, nullptr, 0, 0, 0);  // nothing stays current on a freed context
      OSMesaDestroyContext(osmesa);
    });
  }
  void makeCurrent() {
    if (!OSMesaMakeCurrent(osmesa, buffer.data(), GL_UNSIGNED_BYTE, width, height)) {
      throw std::runtime_error("OSMesa: cannot make the rendering context current");
    }
  }
};

Renderer::Renderer(const CameraModel& camera, int supersampling)
    : context_(std::make_unique<Context>()), camera_(camera), supersampling_(std::clamp(supersampling, 1, 4)) {
  context_->width = camera.width * supersampling_;
  context_->height = camera.height * supersampling_;
  context_->buffer.resize(static_cast<std::size_t>(context_->width) * context_->height * 4);
  Context& context = *context_;
  context.gl.run([&context] {
    context.osmesa = OSMesaCreateContextExt(OSMESA_RGBA, 24, 0, 0, nullptr);
    if (!context.osmesa) throw std::runtime_error("OSMesa: cannot create a rendering context");
    context.makeCurrent();
    glGetIntegerv(GL_DEPTH_BITS, &context.depthBits);
  });
}

Renderer::~Renderer() = default;

void Renderer::setScene(const RenderScene& scene) {
  Context& context = *context_;
  // Textures and one display list per mesh, on the context's thread.
  context.gl.run([&context, &scene] {
    context.makeCurrent();
    if (!context.textures.empty())
      glDeleteTextures(static_cast<GLsizei>(context.textures.size()), context.textures.data());
    for (GLuint l : context.lists) glDeleteLists(l, 1);
    context.textures.assign(scene.textures.size(), 0);
    context.lists.clear();
    context.decalLayers.clear();
    if (!context.textures.empty())
      glGenTextures(static_cast<GLsizei>(context.textures.size()), context.textures.data());
    for (std::size_t i = 0; i < scene.textures.size(); ++i) {
      const RgbImage& texture = scene.textures[i];
      glBindTexture(GL_TEXTURE_2D, context.textures[i]);
      glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
      glTexImage2D(GL_TEXTURE_2D, 0, GL_RGB8, texture.width, texture.height, 0, GL_RGB, GL_UNSIGNED_BYTE,
                   texture.data.data());
      // Small images are cell patterns (the AprilTag): keep their edges sharp.
      const bool cells = texture.width <= 16 && texture.height <= 16;
      // Bilinear without mipmaps: tables are seen at about a texel per pixel, and
      // trilinear filtering halves llvmpipe's frame rate.
      glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, cells ? GL_NEAREST : GL_LINEAR);
      glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, cells ? GL_NEAREST : GL_LINEAR);
      glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, cells ? GL_CLAMP_TO_EDGE : GL_REPEAT);
      glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, cells ? GL_CLAMP_TO_EDGE : GL_REPEAT);
    }
    for (const Mesh& m : scene.meshes) {
      const GLuint list = glGenLists(1);
      glNewList(list, GL_COMPILE);
      const bool textured = m.texture >= 0 && m.texture < static_cast<int>(context.textures.size());
      if (textured) {
        glEnable(GL_TEXTURE_2D);
        glBindTexture(GL_TEXTURE_2D, context.textures[m.texture]);
      } else {
        glDisable(GL_TEXTURE_2D);
      }
      if (m.lit)
        glEnable(GL_LIGHTING);
      else
        glDisable(GL_LIGHTING);
      glBegin(GL_TRIANGLES);
      for (std::uint32_t index : m.triangles) {
        glNormal3fv(m.normals[index].data());
        glColor3fv(m.colors[index].data());
        if (textured) glTexCoord2fv(m.uvs[index].data());
        glVertex3fv(m.positions[index].data());
      }
      glEnd();
      glEndList();
      context.lists.push_back(list);
      context.decalLayers.push_back(m.decalLayer);
    }
  });
  scene_ = scene;
  scene_.meshes.clear();  // uploaded; keep the light and effects
  scene_.textures.clear();
  // Sensor noise: one Gaussian field per scene, a different window of it per frame
  // (drawing 900k normals per frame would cost more than the rendering).
  context.noiseUp.release();
  context.noiseDown.release();
  if (scene.noiseSigma > 0.05f) {
    cv::Mat noise(camera_.height + kNoiseMargin, camera_.width + kNoiseMargin, CV_32FC3);
    cv::RNG rng(scene.noiseSeed);
    rng.fill(noise, cv::RNG::NORMAL, 0, scene.noiseSigma);
    noise.convertTo(context.noiseUp, CV_8UC3);  // negative values saturate to 0
    cv::Mat negated = -noise;
    negated.convertTo(context.noiseDown, CV_8UC3);
  }
  context.frame = 0;
}

RgbImage Renderer::render(const Pose& oMc) {
  const StageTimer timer("render");
  Context& context = *context_;
  const int samples = supersampling_;
  // Draw on the context's thread; the image work below reads its buffer after.
  context.gl.run([&] {
    context.makeCurrent();
    const double bufferWidth = context.width, bufferHeight = context.height;
    // Intrinsics of the supersampled image: pixel centre i of the final image
    // is the centre of samples s*i .. s*i + s - 1.
    const double fx = camera_.fx * samples, fy = camera_.fy * samples;
    const double cx = camera_.cx * samples + 0.5 * (samples - 1), cy = camera_.cy * samples + 0.5 * (samples - 1);
    const double nearPlane = kNear, farPlane = kFar;
    // Camera frame (x right, y down, z forward) to OpenGL clip space, window
    // x = u + 0.5 and window y = H - (v + 0.5) with OpenCV pixel centres.
    const GLdouble projection[16] = {2 * fx / bufferWidth,
                                     0,
                                     0,
                                     0,
                                     0,
                                     2 * fy / bufferHeight,
                                     0,
                                     0,
                                     -(2 * (cx + 0.5) / bufferWidth - 1),
                                     -(1 - 2 * (cy + 0.5) / bufferHeight),
                                     -(farPlane + nearPlane) / (farPlane - nearPlane),
                                     -1,
                                     0,
                                     0,
                                     -2 * farPlane * nearPlane / (farPlane - nearPlane),
                                     0};
    glViewport(0, 0, context.width, context.height);
    glMatrixMode(GL_PROJECTION);
    glLoadMatrixd(projection);
    // Modelview: object -> camera, then camera (y down, z forward) -> GL eye (y up, z back).
    Eigen::Matrix4d cMo = oMc.inverse().matrix();
    cMo.row(1) *= -1.0;
    cMo.row(2) *= -1.0;
    glMatrixMode(GL_MODELVIEW);
    glLoadMatrixd(cMo.data());

    const RenderScene& sc = scene_;
    glClearColor(sc.clearColor.x(), sc.clearColor.y(), sc.clearColor.z(), 1.0f);
    glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
    glEnable(GL_DEPTH_TEST);
    glEnable(GL_NORMALIZE);
    glShadeModel(GL_SMOOTH);
    glEnable(GL_COLOR_MATERIAL);
    glColorMaterial(GL_FRONT_AND_BACK, GL_AMBIENT_AND_DIFFUSE);
    glTexEnvi(GL_TEXTURE_ENV, GL_TEXTURE_ENV_MODE, GL_MODULATE);
    glEnable(GL_LIGHT0);
    // The light direction is given in the object frame: set it under the modelview.
    const GLfloat direction[4] = {sc.light.direction.x(), sc.light.direction.y(), sc.light.direction.z(), 0.0f};
    const Eigen::Vector3f tint = sc.light.tint;
    const GLfloat diffuse[4] = {sc.light.diffuse * tint.x(), sc.light.diffuse * tint.y(), sc.light.diffuse * tint.z(),
                                1};
    const GLfloat ambient[4] = {sc.light.ambient * tint.x(), sc.light.ambient * tint.y(), sc.light.ambient * tint.z(),
                                1};
    const GLfloat none[4] = {0, 0, 0, 1};
    glLightfv(GL_LIGHT0, GL_POSITION, direction);
    glLightfv(GL_LIGHT0, GL_DIFFUSE, diffuse);
    glLightfv(GL_LIGHT0, GL_AMBIENT, none);
    glLightModelfv(GL_LIGHT_MODEL_AMBIENT, ambient);
    // Decals (the tag on its plate, holes in the port) win the depth test.
    for (std::size_t i = 0; i < context.lists.size(); ++i) {
      const int layer = context.decalLayers[i];
      if (layer > 0) {
        glEnable(GL_POLYGON_OFFSET_FILL);
        glPolygonOffset(-1.0f * layer, -4.0f * layer);
      } else {
        glDisable(GL_POLYGON_OFFSET_FILL);
      }
      glCallList(context.lists[i]);
    }
    glFinish();
  });

  const RenderScene& sc = scene_;
  // Downsample (box filter), flip rows (GL's are bottom-up), drop alpha, apply exposure.
  RgbImage image(camera_.width, camera_.height);
  const cv::Mat rgba(context.height, context.width, CV_8UC4, context.buffer.data());
  cv::Mat small = rgba;
  if (samples > 1) cv::resize(rgba, small, cv::Size(camera_.width, camera_.height), 0, 0, cv::INTER_AREA);
  cv::Mat flipped;
  cv::flip(small, flipped, 0);
  cv::Mat out(camera_.height, camera_.width, CV_8UC3, image.data.data());
  cv::cvtColor(flipped, out, cv::COLOR_RGBA2RGB);
  if (std::abs(sc.exposure - 1.0f) > 1e-3f) out.convertTo(out, CV_8UC3, sc.exposure);
  if (sc.blurSigmaPx > 0.25f || !context.noiseUp.empty()) {
    cv::Mat pixels(image.height, image.width, CV_8UC3, image.data.data());
    // Below a quarter pixel a blur changes nothing visible.
    if (sc.blurSigmaPx > 0.25f) cv::GaussianBlur(pixels, pixels, cv::Size(0, 0), sc.blurSigmaPx);
    if (!context.noiseUp.empty()) {
      SeededRandom pick(streamSeed(sc.noiseSeed, context.frame++, 3));
      const cv::Rect window(static_cast<int>(pick.uniform(0, kNoiseMargin)),
                            static_cast<int>(pick.uniform(0, kNoiseMargin)), pixels.cols, pixels.rows);
      cv::add(pixels, context.noiseUp(window), pixels);  // saturating
      cv::subtract(pixels, context.noiseDown(window), pixels);
    }
  }
  return image;
}

std::vector<float> Renderer::depthMap() const {
  Context& context = *context_;
  std::vector<float> depths(static_cast<std::size_t>(camera_.width) * camera_.height,
                            std::numeric_limits<float>::infinity());
  context.gl.run([&] {
    GLint width = 0, height = 0, bytes = 0;
    void* buffer = nullptr;
    if (!OSMesaGetDepthBuffer(context.osmesa, &width, &height, &bytes, &buffer) || !buffer) return;
    const double maxValue = static_cast<double>((1ULL << context.depthBits) - 1);
    const int samples = supersampling_;
    for (int v = 0; v < camera_.height; ++v) {
      const int sampleY = v * samples + (samples - 1) / 2;
      if (sampleY >= height) break;
      for (int u = 0; u < camera_.width; ++u) {
        const int sampleX = u * samples + (samples - 1) / 2;
        if (sampleX >= width) break;
        const std::size_t index = static_cast<std::size_t>(height - 1 - sampleY) * width + sampleX;
        const double stored = bytes == 2 ? static_cast<const std::uint16_t*>(buffer)[index]
                                         : static_cast<const std::uint32_t*>(buffer)[index];
        const double window = stored / maxValue;
        if (window >= 1.0) continue;
        const double ndc = 2.0 * window - 1.0;
        depths[static_cast<std::size_t>(v) * camera_.width + u] =
            static_cast<float>(2.0 * kFar * kNear / ((kFar + kNear) - ndc * (kFar - kNear)));
      }
    }
  });
  return depths;
}

double Renderer::surfaceDepth(double pixelU, double pixelV) const {
  Context& context = *context_;
  GLint width = 0, height = 0, bytes = 0;
  void* buffer = nullptr;
  GLboolean got = GL_FALSE;
  context.gl.run([&] { got = OSMesaGetDepthBuffer(context.osmesa, &width, &height, &bytes, &buffer); });
  if (!got || !buffer) return 0.0;
  const int samples = supersampling_;
  const int sampleX = static_cast<int>(std::lround(pixelU * samples + 0.5 * (samples - 1)));
  const int sampleY = static_cast<int>(std::lround(pixelV * samples + 0.5 * (samples - 1)));
  if (sampleX < 0 || sampleY < 0 || sampleX >= width || sampleY >= height)
    return std::numeric_limits<double>::infinity();
  const std::size_t index = static_cast<std::size_t>(height - 1 - sampleY) * width + sampleX;  // GL rows bottom-up
  // Mesa keeps a 24-bit depth in each 32-bit value (measured: 0.976 * 2^24 at 20 cm).
  const double maxValue = static_cast<double>((1ULL << context.depthBits) - 1);
  const double stored =
      bytes == 2 ? static_cast<const std::uint16_t*>(buffer)[index] : static_cast<const std::uint32_t*>(buffer)[index];
  const double window = stored / maxValue;
  if (window >= 1.0) return std::numeric_limits<double>::infinity();
  const double ndc = 2.0 * window - 1.0;
  return 2.0 * kFar * kNear / ((kFar + kNear) - ndc * (kFar - kNear));
}

}  // namespace hyperservo
