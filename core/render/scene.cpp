#include "render/scene.h"

#include "util/errors.h"
#include "util/seeded_random.h"

#include "render/apriltag_family.h"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <functional>
#include <limits>

namespace hyperservo {

namespace {

using V3 = Eigen::Vector3f;
using V2 = Eigen::Vector2f;

V3 hexColor(const std::string& hex) {
  const unsigned value = static_cast<unsigned>(std::stoul(hex.substr(1), nullptr, 16));
  return V3(((value >> 16) & 255) / 255.0f, ((value >> 8) & 255) / 255.0f, (value & 255) / 255.0f);
}

std::uint8_t toByte(float value) { return static_cast<std::uint8_t>(std::clamp(value, 0.0f, 1.0f) * 255.0f + 0.5f); }

// A smooth value noise in [0, 1], periodic over `period` cells.
float valueNoise(float noiseX, float noiseY, int period, std::uint64_t seed) {
  auto lattice = [&](int cellX, int cellY) {
    cellX = ((cellX % period) + period) % period;
    cellY = ((cellY % period) + period) % period;
    SeededRandom random(streamSeed(seed, static_cast<std::uint64_t>(cellX * 7919 + cellY), 17));
    return static_cast<float>(random.uniform(0, 1));
  };
  const int baseX = static_cast<int>(std::floor(noiseX)), baseY = static_cast<int>(std::floor(noiseY));
  const float fx = noiseX - baseX, fy = noiseY - baseY;
  const float sx = fx * fx * (3 - 2 * fx), sy = fy * fy * (3 - 2 * fy);
  const float corner00 = lattice(baseX, baseY), corner10 = lattice(baseX + 1, baseY),
              corner01 = lattice(baseX, baseY + 1), corner11 = lattice(baseX + 1, baseY + 1);
  return (corner00 * (1 - sx) + corner10 * sx) * (1 - sy) + (corner01 * (1 - sx) + corner11 * sx) * sy;
}

float fractalNoise(float noiseX, float noiseY, int period, std::uint64_t seed) {
  float sum = 0, amplitude = 0.5f;
  for (int octave = 0; octave < 4; ++octave) {
    sum += amplitude * valueNoise(noiseX, noiseY, period << octave, seed + octave);
    noiseX *= 2, noiseY *= 2, amplitude *= 0.5f;
  }
  return sum / 0.9375f;
}

// u, v in [0, 1), tileable. Shaders declare "-> V3": an Eigen expression returned
// by value would refer to temporaries that die with the lambda.
using Shader = std::function<V3(float texU, float texV)>;

RgbImage shade(int size, const Shader& shader) {
  RgbImage image(size, size);
  for (int y = 0; y < size; ++y) {
    for (int x = 0; x < size; ++x) {
      const V3 color = shader((x + 0.5f) / size, (y + 0.5f) / size);
      std::uint8_t* texel = image.pixel(x, y);
      texel[0] = toByte(color.x()), texel[1] = toByte(color.y()), texel[2] = toByte(color.z());
    }
  }
  return image;
}

struct NamedTexture {
  const char* name;
  std::function<RgbImage(std::uint64_t seed)> make;
};

// Table textures the "lab" scene uses...
const std::vector<NamedTexture>& labTables() {
  static const std::vector<NamedTexture> list = {
      {"wood",
       [](std::uint64_t seed) {
         return shade(256, [seed](float texU, float texV) -> V3 {
           const float grain = fractalNoise(texU * 4, texV * 32, 4, seed);
           const float rings =
               0.5f + 0.5f * std::sin(12.0f * static_cast<float>(M_PI) * texV + 6.0f * grain);  // tileable
           return V3(0.55f + 0.15f * rings, 0.38f + 0.1f * rings, 0.22f + 0.06f * rings);
         });
       }},
      {"grey_laminate",
       [](std::uint64_t seed) {
         return shade(256, [seed](float texU, float texV) -> V3 {
           const float noise = fractalNoise(texU * 16, texV * 16, 16, seed);
           return V3(0.62f, 0.63f, 0.64f) + V3::Constant(0.12f * (noise - 0.5f));
         });
       }},
      {"cutting_mat",
       [](std::uint64_t seed) {
         return shade(256, [seed](float texU, float texV) -> V3 {
           const float noise = fractalNoise(texU * 8, texV * 8, 8, seed);
           const bool line = std::fmod(texU * 10, 1.0f) < 0.03f || std::fmod(texV * 10, 1.0f) < 0.03f;
           const V3 base(0.18f, 0.42f + 0.05f * noise, 0.3f);
           return line ? V3(0.75f, 0.8f, 0.75f) : base;
         });
       }},
  };
  return list;
}

// ...and the disjoint set the "unseen" scene uses.
const std::vector<NamedTexture>& unseenTables() {
  static const std::vector<NamedTexture> list = {
      {"dark_marble",
       [](std::uint64_t seed) {
         return shade(256, [seed](float texU, float texV) -> V3 {
           const float noise = fractalNoise(texU * 6, texV * 6, 6, seed);
           const float vein =
               std::pow(std::abs(std::sin(4.0f * static_cast<float>(M_PI) * (texU + texV) + 8.0f * noise)), 12.0f);
           return V3(0.12f, 0.12f, 0.14f) + V3::Constant(0.08f * noise) + V3::Constant(0.6f * vein);
         });
       }},
      {"carpet",
       [](std::uint64_t seed) {
         return shade(256, [seed](float texU, float texV) -> V3 {
           const float red = fractalNoise(texU * 32, texV * 32, 32, seed),
                       green = fractalNoise(texU * 32, texV * 32, 32, seed + 9),
                       blue = fractalNoise(texU * 32, texV * 32, 32, seed + 23);
           return V3(0.5f * red + 0.3f, 0.25f * green + 0.1f, 0.35f * blue + 0.2f);
         });
       }},
      {"blue_checker",
       [](std::uint64_t) {
         return shade(256, [](float texU, float texV) -> V3 {
           const bool odd = (static_cast<int>(texU * 4) + static_cast<int>(texV * 4)) % 2;
           return odd ? V3(0.15f, 0.25f, 0.6f) : V3(0.85f, 0.85f, 0.9f);
         });
       }},
      {"newspaper",
       [](std::uint64_t seed) {
         return shade(256, [seed](float texU, float texV) -> V3 {
           // Rows of "text": short dark dashes on off-white paper.
           const float row = std::fmod(texV * 40, 1.0f);
           const float word = valueNoise(texU * 60, std::floor(texV * 40), 64, seed);
           const bool ink = row > 0.3f && row < 0.7f && word > 0.45f;
           return ink ? V3(0.2f, 0.2f, 0.2f) : V3(0.88f, 0.86f, 0.8f);
         });
       }},
  };
  return list;
}

void addVertex(Mesh& mesh, const V3& position, const V3& normal, const V3& color, const V2& uv) {
  mesh.positions.push_back(position);
  mesh.normals.push_back(normal);
  mesh.colors.push_back(color);
  mesh.uvs.push_back(uv);
}

// The wall of an upright cylinder about the z axis through `axis`, from z0 to
// z1; its normals face out of the axis, or into it for an inner wall.
void addCylinderWall(Mesh& mesh, const V2& axis, float radius, float z0, float z1, const V3& color, bool outward,
                     int segments = 48) {
  const auto base = static_cast<std::uint32_t>(mesh.positions.size());
  for (int i = 0; i <= segments; ++i) {
    const float angle = 2.0f * static_cast<float>(M_PI) * i / segments;
    const V3 radial(std::cos(angle), std::sin(angle), 0.0f);
    const V3 normal = outward ? radial : V3(-radial);
    for (float z : {z0, z1}) {
      addVertex(mesh, V3(axis.x(), axis.y(), z) + radius * radial, normal, color, {0, 0});
    }
  }
  for (int i = 0; i < segments; ++i) {
    const std::uint32_t first = base + 2 * i;
    for (std::uint32_t k : {first, first + 2, first + 1, first + 1, first + 2, first + 3}) mesh.triangles.push_back(k);
  }
}

// A flat ring facing +z at `height` between two radii about `axis`.
void addAnnulus(Mesh& mesh, const V2& axis, float innerRadius, float outerRadius, float height, const V3& color,
                int segments = 48) {
  const auto base = static_cast<std::uint32_t>(mesh.positions.size());
  for (int i = 0; i <= segments; ++i) {
    const float angle = 2.0f * static_cast<float>(M_PI) * i / segments;
    const V3 radial(std::cos(angle), std::sin(angle), 0.0f);
    for (float r : {innerRadius, outerRadius}) {
      addVertex(mesh, V3(axis.x(), axis.y(), height) + r * radial, V3::UnitZ(), color, {0, 0});
    }
  }
  for (int i = 0; i < segments; ++i) {
    const std::uint32_t first = base + 2 * i;
    for (std::uint32_t k : {first, first + 1, first + 2, first + 1, first + 3, first + 2}) mesh.triangles.push_back(k);
  }
}

// A round tube of `radius` along a polyline (the cup's handle).
void addTube(Mesh& mesh, const std::vector<V3>& path, float radius, const V3& color, int sides = 16) {
  const auto base = static_cast<std::uint32_t>(mesh.positions.size());
  for (std::size_t i = 0; i < path.size(); ++i) {
    const V3 along = (path[std::min(i + 1, path.size() - 1)] - path[i > 0 ? i - 1 : 0]).normalized();
    const V3 side = along.unitOrthogonal(), other = along.cross(side);
    for (int j = 0; j <= sides; ++j) {
      const float angle = 2.0f * static_cast<float>(M_PI) * j / sides;
      const V3 normal = std::cos(angle) * side + std::sin(angle) * other;
      addVertex(mesh, path[i] + radius * normal, normal, color, {0, 0});
    }
  }
  for (std::size_t i = 0; i + 1 < path.size(); ++i) {
    for (int j = 0; j < sides; ++j) {
      const std::uint32_t here = base + static_cast<std::uint32_t>(i * (sides + 1) + j), next = here + sides + 1;
      for (std::uint32_t k : {here, next, here + 1, here + 1, next, next + 1}) mesh.triangles.push_back(k);
    }
  }
}

// A mug standing on the table: a thick-walled open cylinder with a glazed
// band below the rim and a loop handle on +x (proportions of a 300 ml mug).
// The handle is its own mesh: a part an observer can tell from the body.
void addWaterCup(std::vector<Mesh>& meshes, const nlohmann::json& appearance, const V3& body, const V3& band) {
  const float radius = appearance.value("radius", 0.04f), height = appearance.value("height", 0.095f);
  const float wall = appearance.value("wall", 0.004f), tube = appearance.value("handle_tube_radius", 0.006f);
  const float reach = appearance.value("handle_reach", 0.025f);
  const V3 inside = body * 0.7f;
  const V2 axis(0.0f, 0.0f);
  Mesh cup;
  const float bandLow = 0.62f * height, bandHigh = 0.74f * height;
  addCylinderWall(cup, axis, radius, 0.0f, bandLow, body, true);
  addCylinderWall(cup, axis, radius, bandLow, bandHigh, band, true);
  addCylinderWall(cup, axis, radius, bandHigh, height, body, true);
  addCylinderWall(cup, axis, radius - wall, 1.5f * wall, height, inside, false);
  addAnnulus(cup, axis, radius - wall, radius, height, body);
  cup.addDisc(V3(0.0f, 0.0f, 1.5f * wall), radius - wall, inside);
  meshes.push_back(std::move(cup));
  // The handle: half a circle in the x-z plane, from 1/4 to 3/4 of the height.
  const float low = 0.26f * height, high = 0.79f * height, middle = 0.5f * (low + high), bend = 0.5f * (high - low);
  std::vector<V3> path;
  for (int i = 0; i <= 16; ++i) {
    const float angle = -0.5f * static_cast<float>(M_PI) + static_cast<float>(M_PI) * i / 16;
    path.emplace_back(radius - 0.5f * tube + (reach + 0.5f * tube) * std::cos(angle), 0.0f,
                      middle + bend * std::sin(angle));
  }
  Mesh handle;
  addTube(handle, path, tube, body);
  meshes.push_back(std::move(handle));
}

}  // namespace

void Mesh::addQuad(const V3& cornerA, const V3& cornerB, const V3& cornerC, const V3& cornerD, const V3& color,
                   const V2& uvA, const V2& uvC) {
  const auto base = static_cast<std::uint32_t>(positions.size());
  const V3 normal = (cornerB - cornerA).cross(cornerD - cornerA).normalized();
  addVertex(*this, cornerA, normal, color, uvA);
  addVertex(*this, cornerB, normal, color, {uvC.x(), uvA.y()});
  addVertex(*this, cornerC, normal, color, uvC);
  addVertex(*this, cornerD, normal, color, {uvA.x(), uvC.y()});
  for (std::uint32_t i : {0u, 1u, 2u, 0u, 2u, 3u}) triangles.push_back(base + i);
}

void Mesh::addBox(const V3& lo, const V3& hi, const V3& color) {
  const V3 corners[8] = {{lo.x(), lo.y(), lo.z()}, {hi.x(), lo.y(), lo.z()}, {hi.x(), hi.y(), lo.z()},
                         {lo.x(), hi.y(), lo.z()}, {lo.x(), lo.y(), hi.z()}, {hi.x(), lo.y(), hi.z()},
                         {hi.x(), hi.y(), hi.z()}, {lo.x(), hi.y(), hi.z()}};
  addQuad(corners[4], corners[5], corners[6], corners[7], color);  // top
  addQuad(corners[3], corners[2], corners[1], corners[0], color);  // bottom
  addQuad(corners[0], corners[1], corners[5], corners[4], color);
  addQuad(corners[1], corners[2], corners[6], corners[5], color);
  addQuad(corners[2], corners[3], corners[7], corners[6], color);
  addQuad(corners[3], corners[0], corners[4], corners[7], color);
}

void Mesh::addDisc(const V3& centre, float radius, const V3& color, int segments) {
  const auto base = static_cast<std::uint32_t>(positions.size());
  addVertex(*this, centre, V3::UnitZ(), color, {0.5f, 0.5f});
  for (int i = 0; i < segments; ++i) {
    const float angle = 2.0f * static_cast<float>(M_PI) * i / segments;
    addVertex(*this, centre + radius * V3(std::cos(angle), std::sin(angle), 0), V3::UnitZ(), color, {0.5f, 0.5f});
  }
  for (int i = 0; i < segments; ++i) {
    triangles.push_back(base);
    triangles.push_back(base + 1 + i);
    triangles.push_back(base + 1 + (i + 1) % segments);
  }
}

void Mesh::addEllipsoid(const V3& centre, const V3& radii, const V3& color, int slices, int stacks) {
  const auto base = static_cast<std::uint32_t>(positions.size());
  for (int i = 0; i <= stacks; ++i) {
    const float phi = static_cast<float>(M_PI) * i / stacks;
    for (int j = 0; j <= slices; ++j) {
      const float theta = 2.0f * static_cast<float>(M_PI) * j / slices;
      const V3 unit(std::sin(phi) * std::cos(theta), std::sin(phi) * std::sin(theta), std::cos(phi));
      addVertex(*this, centre + unit.cwiseProduct(radii), unit.cwiseQuotient(radii).normalized(), color, {0, 0});
    }
  }
  for (int i = 0; i < stacks; ++i) {
    for (int j = 0; j < slices; ++j) {
      const std::uint32_t vertex = base + i * (slices + 1) + j, above = vertex + slices + 1;
      for (std::uint32_t k : {vertex, above, vertex + 1, vertex + 1, above, above + 1}) triangles.push_back(k);
    }
  }
}

std::vector<std::uint8_t> aprilTagCells(const std::string& family, int id, const std::string& where, int& totalWidth,
                                        int& borderWidth) {
  const AprilTagFamily tags(family, where);
  apriltag_family_t* tagFamily = tags.get();
  if (id < 0 || id >= static_cast<int>(tagFamily->ncodes)) {
    throw InputError(where + ": appearance.id: " + std::to_string(id) + " is not a " + family + " id (0.." +
                     std::to_string(tagFamily->ncodes - 1) + ")");
  }
  image_u8_t* im = apriltag_to_image(tagFamily, id);
  totalWidth = tagFamily->total_width;
  borderWidth = tagFamily->width_at_border;
  std::vector<std::uint8_t> cells(static_cast<std::size_t>(totalWidth) * totalWidth);
  for (int y = 0; y < totalWidth; ++y)
    for (int x = 0; x < totalWidth; ++x) cells[y * totalWidth + x] = im->buf[y * im->stride + x] > 127;
  // libapriltag allocates both with calloc and does not export image_u8_destroy.
  std::free(im->buf);
  std::free(im);
  return cells;
}

std::vector<Mesh> objectMeshes(const ObjectModel& object, std::vector<RgbImage>& textures) {
  std::vector<Mesh> meshes;
  const nlohmann::json& appearance = object.appearance;
  const std::string type = appearance.value("type", "");
  auto vec3 = [&](const char* key, V3 fallback) {
    if (!appearance.contains(key)) return fallback;
    const auto& value = appearance.at(key);
    return V3(value.at(0).get<float>(), value.at(1).get<float>(), value.at(2).get<float>());
  };
  if (type == "apriltag") {
    int total = 0, border = 0;
    const std::vector<std::uint8_t> cells = aprilTagCells(appearance.value("family", "tag36h11"),
                                                          appearance.value("id", 0), object.sourceFile, total, border);
    // The black square's outer corners are the keypoints: it spans the model's
    // black_border_size, centred on the keypoint centroid; image row 0 is +y.
    const float blackSize = appearance.value("black_border_size", 0.06f);
    const float cell = blackSize / border;
    const V3 centre = object.centroid().cast<float>();
    const float half = 0.5f * cell * total;
    RgbImage tag(total, total);
    for (int y = 0; y < total; ++y)
      for (int x = 0; x < total; ++x) {
        std::uint8_t* texel = tag.pixel(x, y);
        texel[0] = texel[1] = texel[2] = cells[y * total + x] ? 245 : 12;
      }
    textures.push_back(std::move(tag));
    const V3 plate = vec3("plate_size", V3(blackSize * 1.4f, blackSize * 1.4f, 0.002f));
    Mesh base;
    base.addBox(V3(centre.x() - plate.x() / 2, centre.y() - plate.y() / 2, centre.z() - plate.z()),
                V3(centre.x() + plate.x() / 2, centre.y() + plate.y() / 2, centre.z()), V3(0.96f, 0.96f, 0.96f));
    meshes.push_back(std::move(base));
    Mesh face;
    face.texture = static_cast<int>(textures.size()) - 1;
    // uv (0, 0) is the tag image's top-left cell: object (-x, +y).
    face.addQuad(V3(centre.x() - half, centre.y() + half, centre.z()),
                 V3(centre.x() - half, centre.y() - half, centre.z()),
                 V3(centre.x() + half, centre.y() - half, centre.z()),
                 V3(centre.x() + half, centre.y() + half, centre.z()), V3(1, 1, 1), V2(0, 0), V2(1, 1));
    // addQuad maps a->uvA, c->uvC with b = (uvC.x, uvA.y): re-map for this winding.
    const std::size_t uvCount = face.uvs.size();
    face.uvs[uvCount - 4] = V2(0, 0);  // (-x, +y)
    face.uvs[uvCount - 3] = V2(0, 1);  // (-x, -y)
    face.uvs[uvCount - 2] = V2(1, 1);  // (+x, -y)
    face.uvs[uvCount - 1] = V2(1, 0);  // (+x, +y)
    face.decalLayer = 1;
    meshes.push_back(std::move(face));
  } else if (type == "charging_port") {
    const V3 lo = vec3("plate_min", V3(-0.015f, -0.03f, -0.01f)), hi = vec3("plate_max", V3(0.09f, 0.015f, 0.0f));
    Mesh plate;
    plate.addBox(lo, hi, V3(0.22f, 0.23f, 0.25f));
    meshes.push_back(std::move(plate));
    Mesh holes, pins;
    const float radius = appearance.value("hole_radius", 0.004f);
    for (const Keypoint& k : object.keypoints) {
      holes.addDisc(k.position.cast<float>(), radius, V3(0.02f, 0.02f, 0.02f));
      pins.addDisc(k.position.cast<float>(), radius * 0.45f, V3(0.35f, 0.3f, 0.15f));  // a brass pin in each hole
    }
    holes.lit = false;
    holes.decalLayer = 1;
    pins.decalLayer = 2;
    meshes.push_back(std::move(holes));
    meshes.push_back(std::move(pins));  // drawn over the holes (a later mesh wins the depth offset)
  } else if (type == "toy_horse") {
    // A horse lying on its side: its profile in the x-y plane, 4 cm thick.
    Mesh horse;
    const V3 brown(0.55f, 0.33f, 0.16f);
    horse.addEllipsoid(V3(0.062f, 0.047f, 0.016f), V3(0.036f, 0.021f, 0.012f), brown);                // body
    horse.addEllipsoid(V3(0.095f, 0.07f, 0.016f), V3(0.014f, 0.009f, 0.011f), brown);                 // neck
    horse.addEllipsoid(V3(0.111f, 0.083f, 0.02f), V3(0.015f, 0.01f, 0.014f), brown);                  // head
    horse.addEllipsoid(V3(0.034f, 0.018f, 0.014f), V3(0.006f, 0.017f, 0.01f), brown);                 // front leg
    horse.addEllipsoid(V3(0.088f, 0.018f, 0.014f), V3(0.006f, 0.017f, 0.01f), brown);                 // back leg
    horse.addEllipsoid(V3(0.02f, 0.056f, 0.012f), V3(0.012f, 0.004f, 0.006f), V3(0.3f, 0.2f, 0.1f));  // tail
    meshes.push_back(std::move(horse));
    // Dark round marks (hooves, eye, saddle) whose centres are the keypoints,
    // each on a short stud of the body's colour so it faces the camera unhidden.
    Mesh studs, marks;
    for (const Keypoint& k : object.keypoints) {
      const V3 position = k.position.cast<float>();
      const float radius = 0.0035f;
      studs.addBox(V3(position.x() - 0.6f * radius, position.y() - 0.6f * radius, 0.004f),
                   V3(position.x() + 0.6f * radius, position.y() + 0.6f * radius, position.z() - 0.0005f), brown);
      marks.addDisc(position, radius, V3(0.02f, 0.02f, 0.02f));
    }
    meshes.push_back(std::move(studs));
    marks.lit = false;
    marks.decalLayer = 1;
    meshes.push_back(std::move(marks));
  } else if (type == "water_cup") {
    addWaterCup(meshes, appearance, vec3("body_color", V3(0.78f, 0.82f, 0.86f)),
                vec3("band_color", V3(0.55f, 0.12f, 0.1f)));
  } else {
    // Any other object: a small coloured marker at each keypoint.
    Mesh marks;
    for (const Keypoint& k : object.keypoints) {
      marks.addEllipsoid(k.position.cast<float>(), V3::Constant(0.004f), hexColor(k.color), 12, 8);
    }
    meshes.push_back(std::move(marks));
  }
  return meshes;
}

RenderScene buildScene(const ObjectModel& object, const SceneStyle& style) {
  RenderScene scene;
  scene.meshes = objectMeshes(object, scene.textures);
  SeededRandom random(streamSeed(style.seed, 0, 31));

  // The table under the object: its lowest point along style.up rests on it.
  // `toWorld` turns the table's frame (z up) into the object frame.
  const Eigen::Quaternionf toWorld =
      Eigen::Quaternionf::FromTwoVectors(V3::UnitZ(), style.up.normalized().cast<float>());
  const V3 up = toWorld * V3::UnitZ();
  float bottom = std::numeric_limits<float>::infinity();
  for (const Mesh& m : scene.meshes)
    for (const V3& p : m.positions) bottom = std::min(bottom, p.dot(up));
  if (!std::isfinite(bottom)) bottom = 0.0f;
  if (up.isApprox(V3::UnitZ())) bottom = std::min(bottom, 0.0f);  // as before: never above the object frame's origin
  const bool unseen = style.kind == SceneKind::Unseen;
  std::string tableName = "plain";
  RgbImage table;
  if (style.kind == SceneKind::Plain) {
    table = shade(4, [](float, float) { return V3(0.55f, 0.55f, 0.55f); });
  } else if (unseen && !style.backgroundImages.empty() && random.uniform(0, 1) < 0.5) {
    const auto& file =
        style.backgroundImages[static_cast<std::size_t>(random.uniform(0, 1) * style.backgroundImages.size())];
    table = loadImage(file);
    tableName = file;
  } else {
    const auto& set = unseen ? unseenTables() : labTables();
    const auto& pick = set[static_cast<std::size_t>(random.uniform(0, 1) * set.size()) % set.size()];
    table = pick.make(random.next());
    tableName = pick.name;
  }
  scene.textures.push_back(std::move(table));
  Mesh tableMesh;
  tableMesh.texture = static_cast<int>(scene.textures.size()) - 1;
  const V3 centroid = object.centroid().cast<float>();
  const V3 centre = centroid + (bottom - centroid.dot(up)) * up;  // under the centroid, on the table
  const V3 ex = toWorld * V3::UnitX(), ey = toWorld * V3::UnitY();
  const float half = 0.6f, tile = 0.2f;  // a 1.2 m table, texture tiles of 20 cm
  tableMesh.addQuad(centre - half * ex - half * ey, centre + half * ex - half * ey, centre + half * ex + half * ey,
                    centre - half * ex + half * ey, V3(1, 1, 1), V2(0, 0), V2(2 * half / tile, 2 * half / tile));
  scene.meshes.insert(scene.meshes.begin(), std::move(tableMesh));

  // Light and camera effects: moderate in the lab, wider and tinted when unseen.
  if (style.kind != SceneKind::Plain) {
    const double tilt = unseen ? random.uniform(0.3, 1.2) : random.uniform(0.0, 0.5);
    const double azimuth = random.uniform(-M_PI, M_PI);
    scene.light.direction =
        toWorld * V3(static_cast<float>(std::sin(tilt) * std::cos(azimuth)),
                     static_cast<float>(std::sin(tilt) * std::sin(azimuth)), static_cast<float>(std::cos(tilt)));
    scene.light.diffuse = static_cast<float>(unseen ? random.uniform(0.4, 0.9) : random.uniform(0.6, 0.8));
    scene.light.ambient = static_cast<float>(unseen ? random.uniform(0.15, 0.45) : random.uniform(0.3, 0.4));
    if (unseen) {
      scene.light.tint =
          V3(static_cast<float>(random.uniform(0.8, 1.1)), static_cast<float>(random.uniform(0.85, 1.05)),
             static_cast<float>(random.uniform(0.7, 1.1)));
    }
    scene.exposure = static_cast<float>(unseen ? random.uniform(0.7, 1.35) : random.uniform(0.9, 1.1));
    scene.blurSigmaPx = static_cast<float>(unseen ? random.uniform(0.0, 1.2) : random.uniform(0.0, 0.5));
    scene.noiseSigma = static_cast<float>(unseen ? random.uniform(1.0, 6.0) : random.uniform(0.0, 2.0));
    scene.noiseSeed = random.next();
  } else {
    scene.light.direction = toWorld * scene.light.direction;
  }
  scene.clearColor = V3(0.08f, 0.08f, 0.09f);
  scene.description = tableName;
  return scene;
}

}  // namespace hyperservo
