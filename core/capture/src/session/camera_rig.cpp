// Geometric cameras: projection, Brown–Conrady distortion, COLMAP and OpenCV imports (docs/science.md §2.4).
#include "perfuse/capture/camera_rig.h"

#include <cmath>
#include <fstream>
#include <limits>
#include <map>
#include <set>
#include <sstream>

#include <fmt/format.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>

#include "perfuse/base/atomic_file.h"
#include "perfuse/base/error.h"
#include "perfuse/base/input_limits.h"
#include "perfuse/base/parallel.h"
#include "perfuse/base/text.h"
#include "perfuse/capture/opencv_yaml.h"
#include "sampling.h"

namespace perfuse::capture {

namespace {

[[noreturn]] void bad(const std::string& what, const std::string& message) {
  throw Error(ErrorCode::kInvalidArgument, what + ": " + message);
}

Mat3d quaternion_rotation(double w, double x, double y, double z) {
  const double n = std::sqrt(w * w + x * x + y * y + z * z);
  w /= n, x /= n, y /= n, z /= n;
  return {1 - 2 * (y * y + z * z), 2 * (x * y - w * z),     2 * (x * z + w * y),
          2 * (x * y + w * z),     1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
          2 * (x * z - w * y),     2 * (y * z + w * x),     1 - 2 * (x * x + y * y)};
}

// Shepperd's method: the quaternion (w, x, y, z) of a rotation matrix, w >= 0.
std::array<double, 4> rotation_quaternion(const Mat3d& r) {
  const double trace = r[0] + r[4] + r[8];
  std::array<double, 4> q;
  if (trace > 0) {
    const double s = 0.5 / std::sqrt(trace + 1.0);
    q = {0.25 / s, (r[7] - r[5]) * s, (r[2] - r[6]) * s, (r[3] - r[1]) * s};
  } else if (r[0] > r[4] && r[0] > r[8]) {
    const double s = 2.0 * std::sqrt(1.0 + r[0] - r[4] - r[8]);
    q = {(r[7] - r[5]) / s, 0.25 * s, (r[1] + r[3]) / s, (r[2] + r[6]) / s};
  } else if (r[4] > r[8]) {
    const double s = 2.0 * std::sqrt(1.0 + r[4] - r[0] - r[8]);
    q = {(r[2] - r[6]) / s, (r[1] + r[3]) / s, 0.25 * s, (r[5] + r[7]) / s};
  } else {
    const double s = 2.0 * std::sqrt(1.0 + r[8] - r[0] - r[4]);
    q = {(r[3] - r[1]) / s, (r[2] + r[6]) / s, (r[5] + r[7]) / s, 0.25 * s};
  }
  if (q[0] < 0) q = {-q[0], -q[1], -q[2], -q[3]};
  return q;
}

std::string camera_name_from_image(const std::string& image_name) {
  const std::filesystem::path path(image_name);
  auto first = path.begin();
  if (first != path.end() && std::next(first) != path.end()) return first->string();
  return path.stem().string();
}

std::ifstream open_text(const std::filesystem::path& path) {
  if (!std::filesystem::exists(path)) {
    throw Error(ErrorCode::kFileNotFound, fmt::format("{}: no such file", path.string()));
  }
  check_text_file_size(path);
  std::ifstream in(path);
  if (!in) throw Error(ErrorCode::kFileRead, fmt::format("{}: cannot be read", path.string()));
  return in;
}

}  // namespace

Vec3d Camera::centre() const {
  const Mat3d& r = rotation;
  const Vec3d& t = translation;
  return {-(r[0] * t[0] + r[3] * t[1] + r[6] * t[2]), -(r[1] * t[0] + r[4] * t[1] + r[7] * t[2]),
          -(r[2] * t[0] + r[5] * t[1] + r[8] * t[2])};
}

Vec3d Camera::to_camera(const Vec3d& p) const {
  const Mat3d& r = rotation;
  return {r[0] * p[0] + r[1] * p[1] + r[2] * p[2] + translation[0],
          r[3] * p[0] + r[4] * p[1] + r[5] * p[2] + translation[1],
          r[6] * p[0] + r[7] * p[1] + r[8] * p[2] + translation[2]};
}

std::array<double, 2> Camera::distort(double x_u, double y_u) const {
  const double r2 = x_u * x_u + y_u * y_u;
  const double scale = 1.0 + k1 * r2 + k2 * r2 * r2;
  return {x_u * scale, y_u * scale};
}

std::array<double, 2> Camera::undistort(double x_d, double y_d) const {
  if (k1 == 0.0 && k2 == 0.0) return {x_d, y_d};
  // Fixed point x_u = x_d / s(r(x_u)), then Newton on the radius for the last digits.
  double x = x_d, y = y_d;
  for (int i = 0; i < 20; ++i) {
    const double r2 = x * x + y * y;
    const double scale = 1.0 + k1 * r2 + k2 * r2 * r2;
    x = x_d / scale, y = y_d / scale;
  }
  const double rd = std::hypot(x_d, y_d);
  if (rd == 0.0) return {0.0, 0.0};
  double r = std::hypot(x, y);
  for (int i = 0; i < 8; ++i) {
    const double f = r * (1 + k1 * r * r + k2 * r * r * r * r) - rd;
    const double df = 1 + 3 * k1 * r * r + 5 * k2 * r * r * r * r;
    if (df <= 0) break;
    const double step = f / df;
    r -= step;
    if (std::abs(step) < 1e-15) break;
  }
  return {x_d * r / rd, y_d * r / rd};
}

bool Camera::project(const Vec3d& world, double& pixel_x, double& pixel_y) const {
  const Vec3d c = to_camera(world);
  if (!(c[2] > 1e-12)) return false;
  const auto d = distort(c[0] / c[2], c[1] / c[2]);
  pixel_x = fx * d[0] + cx;
  pixel_y = fy * d[1] + cy;
  return true;
}

Vec3d Camera::pixel_ray(double pixel_x, double pixel_y) const {
  const auto u = undistort((pixel_x - cx) / fx, (pixel_y - cy) / fy);
  const Mat3d& r = rotation;
  const double x = u[0], y = u[1], z = 1.0;
  Vec3d d{r[0] * x + r[3] * y + r[6] * z, r[1] * x + r[4] * y + r[7] * z, r[2] * x + r[5] * y + r[8] * z};
  const double n = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
  return {d[0] / n, d[1] / n, d[2] / n};
}

void check_camera(const Camera& camera, const std::string& what) {
  const std::string who = fmt::format("{}: camera \"{}\"", what, camera.name);
  if (camera.name.empty()) bad(what, "a camera has no name");
  if (camera.width <= 0 || camera.height <= 0)
    bad(who, fmt::format("image size {} × {}, expected positive", camera.width, camera.height));
  for (double value : {camera.fx, camera.fy}) {
    if (!(std::isfinite(value) && value > 0)) bad(who, fmt::format("focal length {}, expected > 0", value));
  }
  for (double value : {camera.cx, camera.cy, camera.k1, camera.k2, camera.translation[0],
                       camera.translation[1], camera.translation[2]}) {
    if (!std::isfinite(value)) bad(who, "a parameter is not finite");
  }
  const Mat3d& r = camera.rotation;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      const double dot = r[i * 3] * r[j * 3] + r[i * 3 + 1] * r[j * 3 + 1] + r[i * 3 + 2] * r[j * 3 + 2];
      if (!(std::abs(dot - (i == j ? 1.0 : 0.0)) < 1e-6)) bad(who, "rotation is not orthonormal");
    }
  }
  const double det = r[0] * (r[4] * r[8] - r[5] * r[7]) - r[1] * (r[3] * r[8] - r[5] * r[6]) +
                     r[2] * (r[3] * r[7] - r[4] * r[6]);
  if (!(det > 0)) bad(who, "rotation has determinant −1 (a reflection), expected +1");
}

namespace {

// One cameras.txt line, CAMERA_ID MODEL WIDTH HEIGHT PARAMS…, as the camera's id and intrinsics (principal
// point moved to Perfuse's pixel centres); the radial models only. Fails naming `where`.
std::pair<long, Camera> colmap_intrinsics(const std::string& line, const std::string& where) {
  std::istringstream fields(line);
  long id;
  std::string model;
  Camera camera;
  if (!(fields >> id >> model >> camera.width >> camera.height))
    bad(where, "expected CAMERA_ID MODEL WIDTH HEIGHT PARAMS…");
  std::vector<double> p;
  for (double value; fields >> value;)
    p.push_back(value);
  if (!fields.eof()) bad(where, "a parameter is not a number");
  const std::map<std::string, std::size_t> counts = {
      {"SIMPLE_PINHOLE", 3}, {"PINHOLE", 4}, {"SIMPLE_RADIAL", 4}, {"RADIAL", 5}, {"OPENCV", 8}};
  const auto count = counts.find(model);
  if (count == counts.end()) {
    bad(where,
        fmt::format("camera model {} is not supported (expected SIMPLE_PINHOLE, PINHOLE, "
                    "SIMPLE_RADIAL, RADIAL or OPENCV: the radial K1, K2 model of docs/science.md §2.4)",
                    model));
  }
  if (p.size() != count->second)
    bad(where, fmt::format("model {} has {} parameters, found {}", model, count->second, p.size()));
  if (model == "PINHOLE" || model == "OPENCV") {
    camera.fx = p[0], camera.fy = p[1], camera.cx = p[2], camera.cy = p[3];
  } else {
    camera.fx = camera.fy = p[0], camera.cx = p[1], camera.cy = p[2];
  }
  if (model == "SIMPLE_RADIAL") camera.k1 = p[3];
  if (model == "RADIAL") camera.k1 = p[3], camera.k2 = p[4];
  if (model == "OPENCV") {
    camera.k1 = p[4], camera.k2 = p[5];
    if (p[6] != 0.0 || p[7] != 0.0)
      bad(where, "OPENCV tangential terms p1, p2 are not zero (docs/science.md §2.4 has radial terms only)");
  }
  camera.cx -= 0.5, camera.cy -= 0.5;  // COLMAP: pixel centres at +0.5
  return {id, camera};
}

// Every camera of cameras.txt by CAMERA_ID; fails on a repeated id.
std::map<long, Camera> read_colmap_intrinsics(const std::filesystem::path& cameras_txt) {
  std::map<long, Camera> intrinsics;
  std::ifstream in = open_text(cameras_txt);
  std::string line;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    line = trim(line);
    if (line.empty() || line[0] == '#') continue;
    const std::string where = fmt::format("{}:{}", cameras_txt.string(), number);
    const auto [id, camera] = colmap_intrinsics(line, where);
    if (!intrinsics.emplace(id, camera).second) bad(where, fmt::format("CAMERA_ID {} repeats", id));
  }
  return intrinsics;
}

// One images.txt pose line, IMAGE_ID QW QX QY QZ TX TY TZ CAMERA_ID NAME, as its camera: the intrinsics
// of CAMERA_ID, the name from the image's, the world-to-camera rotation and translation. Fails naming
// `where`.
Camera colmap_image_camera(const std::string& line, const std::string& where,
                           const std::map<long, Camera>& intrinsics,
                           const std::filesystem::path& cameras_txt) {
  std::istringstream fields(line);
  long image_id, camera_id;
  double qw, qx, qy, qz;
  Vec3d t;
  std::string name;
  if (!(fields >> image_id >> qw >> qx >> qy >> qz >> t[0] >> t[1] >> t[2] >> camera_id >> name))
    bad(where, "expected IMAGE_ID QW QX QY QZ TX TY TZ CAMERA_ID NAME");
  const auto found = intrinsics.find(camera_id);
  if (found == intrinsics.end())
    bad(where, fmt::format("CAMERA_ID {} is not in {}", camera_id, cameras_txt.string()));
  if (!(std::hypot(std::hypot(qw, qx), std::hypot(qy, qz)) > 1e-12)) bad(where, "quaternion is zero");
  Camera camera = found->second;
  camera.name = camera_name_from_image(name);
  camera.rotation = quaternion_rotation(qw, qx, qy, qz);
  camera.translation = t;
  return camera;
}

}  // namespace

std::vector<Camera> read_colmap_cameras(const std::filesystem::path& cameras_txt,
                                        const std::filesystem::path& images_txt) {
  const std::map<long, Camera> intrinsics = read_colmap_intrinsics(cameras_txt);
  // images.txt: a pose line per image, each followed by its 2D points line (which may be empty).
  std::vector<Camera> cameras;
  std::ifstream in = open_text(images_txt);
  std::string line;
  int number = 0;
  bool expect_points = false;
  while (std::getline(in, line)) {
    ++number;
    const std::string trimmed = trim(line);
    if (!trimmed.empty() && trimmed[0] == '#') continue;
    if (expect_points) {  // the 2D points line (may be empty)
      expect_points = false;
      continue;
    }
    if (trimmed.empty()) continue;
    const std::string where = fmt::format("{}:{}", images_txt.string(), number);
    const Camera camera = colmap_image_camera(trimmed, where, intrinsics, cameras_txt);
    for (const Camera& other : cameras) {
      if (other.name == camera.name) bad(where, fmt::format("camera name \"{}\" repeats", camera.name));
    }
    check_camera(camera, where);
    cameras.push_back(camera);
    expect_points = true;
  }
  if (cameras.empty()) bad(images_txt.string(), "no images (expected one per rig camera)");
  return cameras;
}

void write_colmap_cameras(const std::vector<Camera>& cameras, const std::filesystem::path& folder) {
  std::ostringstream camera_lines, image_lines;
  camera_lines << "# Camera list with one line of data per camera:\n"
               << "#   CAMERA_ID, MODEL, WIDTH, HEIGHT, PARAMS[]\n";
  image_lines << "# Image list with two lines of data per image:\n"
              << "#   IMAGE_ID, QW, QX, QY, QZ, TX, TY, TZ, CAMERA_ID, NAME\n"
              << "#   POINTS2D[] as (X, Y, POINT3D_ID)\n";
  for (std::size_t i = 0; i < cameras.size(); ++i) {
    const Camera& c = cameras[i];
    if (c.fx == c.fy) {
      camera_lines << fmt::format("{} RADIAL {} {} {:.17g} {:.17g} {:.17g} {:.17g} {:.17g}\n", i + 1, c.width,
                                  c.height, c.fx, c.cx + 0.5, c.cy + 0.5, c.k1, c.k2);
    } else {
      camera_lines << fmt::format("{} OPENCV {} {} {:.17g} {:.17g} {:.17g} {:.17g} {:.17g} {:.17g} 0 0\n",
                                  i + 1, c.width, c.height, c.fx, c.fy, c.cx + 0.5, c.cy + 0.5, c.k1, c.k2);
    }
    const auto q = rotation_quaternion(c.rotation);
    image_lines << fmt::format("{} {:.17g} {:.17g} {:.17g} {:.17g} {:.17g} {:.17g} {:.17g} {} {}.png\n\n",
                               i + 1, q[0], q[1], q[2], q[3], c.translation[0], c.translation[1],
                               c.translation[2], i + 1, c.name);
  }
  for (const auto& [file, text] :
       {std::pair{"cameras.txt", camera_lines.str()}, std::pair{"images.txt", image_lines.str()}}) {
    write_text_atomically(folder / file, text);
  }
}

namespace {

OpencvYamlNode required(const OpencvYamlNode& map, const char* key, const std::string& where) {
  const auto value = map.find(key);
  if (!value) bad(where, fmt::format("missing key \"{}\"", key));
  return *value;
}

// The matrix `key` of `map` as rows × cols doubles (rows = 0: any shape). The declared size first: a
// camera's matrices are at most 16 × 16, and before our own parser OpenCV allocated what a mangled
// "rows" declared (the 10-minute opencv_rig_fuzz run).
std::vector<double> required_matrix(const OpencvYamlNode& map, const char* key, int rows, int cols,
                                    const std::string& where) {
  const OpencvYamlNode value = required(map, key, where);
  constexpr int kLargest = 16;
  const auto declared = [&](const char* name) -> std::int64_t {
    const auto node = value.find(name);
    const auto number = node ? node->integer() : std::nullopt;
    return number ? *number : -1;
  };
  const std::int64_t declared_rows = declared("rows"), declared_cols = declared("cols");
  const auto data = value.find("data");
  if (!value.is_map() || declared_rows < 1 || declared_rows > kLargest || declared_cols < 1 ||
      declared_cols > kLargest || !data || data->size() != std::size_t(declared_rows * declared_cols))
    bad(value.where(),
        fmt::format("key \"{}\" is not an opencv-matrix of integer rows and cols 1 … {} with rows × cols "
                    "data values",
                    key, kLargest));
  const OpencvMatrix matrix = value.matrix();
  if (rows > 0 && (matrix.rows * matrix.cols != rows * cols)) {
    bad(value.where(),
        fmt::format("key \"{}\" is {} × {}, expected {} × {}", key, matrix.rows, matrix.cols, rows, cols));
  }
  return matrix.values;
}

int required_int(const OpencvYamlNode& map, const char* key, const std::string& where) {
  const auto value = map.find(key);
  const auto number = value ? value->integer() : std::nullopt;
  if (!number || *number < std::numeric_limits<int>::min() || *number > std::numeric_limits<int>::max())
    bad(value ? value->where() : where, fmt::format("key \"{}\" must be an integer", key));
  return static_cast<int>(*number);
}

// The rotation matrix of a Rodrigues vector (axis × angle), as cv::Rodrigues computes it.
Mat3d rodrigues_rotation(const std::vector<double>& rvec) {
  cv::Mat r;
  cv::Rodrigues(cv::Mat(3, 1, CV_64F, const_cast<double*>(rvec.data())), r);
  Mat3d rotation;
  for (int i = 0; i < 9; ++i)
    rotation[i] = r.at<double>(i / 3, i % 3);
  return rotation;
}

Camera opencv_camera(const OpencvYamlNode& node, const std::string& where, const std::string& default_name) {
  Camera camera;
  if (const auto name = node.find("name")) {
    const auto text = name->text();
    if (!text || text->empty() || name->number())
      bad(name->where(), "key \"name\" must be a string (quote a name that reads as a number: \"0\")");
    camera.name = *text;
  } else if (default_name.empty()) {
    bad(where, "missing key \"name\"");
  } else {
    camera.name = default_name;
  }
  camera.width = required_int(node, "image_width", where);
  camera.height = required_int(node, "image_height", where);
  const std::vector<double> k = required_matrix(node, "camera_matrix", 3, 3, where);
  if (std::abs(k[1]) > 1e-9 || k[3] != 0 || k[6] != 0 || k[7] != 0 || k[8] != 1) {
    bad(node.find("camera_matrix")->where(),
        "camera_matrix must be [fx 0 cx; 0 fy cy; 0 0 1] (zero skew, docs/science.md §2.4)");
  }
  camera.fx = k[0], camera.fy = k[4];
  camera.cx = k[2], camera.cy = k[5];
  const std::vector<double> d = required_matrix(node, "distortion_coefficients", 0, 0, where);
  const std::string d_where = node.find("distortion_coefficients")->where();
  if (d.size() < 2) bad(d_where, "distortion_coefficients needs at least k1, k2");
  camera.k1 = d[0], camera.k2 = d[1];
  for (std::size_t i = 2; i < d.size(); ++i) {
    if (d[i] != 0.0)
      bad(d_where,
          fmt::format("distortion_coefficients[{}] is {}, expected 0 (docs/science.md §2.4: K1, K2 only)", i,
                      d[i]));
  }
  if (node.find("rotation_matrix")) {
    const std::vector<double> r = required_matrix(node, "rotation_matrix", 3, 3, where);
    std::copy(r.begin(), r.end(), camera.rotation.begin());
  } else if (node.find("rvec")) {
    camera.rotation = rodrigues_rotation(required_matrix(node, "rvec", 3, 1, where));
  } else {
    bad(where, "missing key \"rotation_matrix\" (or \"rvec\")");
  }
  const std::vector<double> t = required_matrix(node, "tvec", 3, 1, where);
  std::copy(t.begin(), t.end(), camera.translation.begin());
  check_camera(camera, where);
  return camera;
}

}  // namespace

std::vector<Camera> read_opencv_cameras(const std::filesystem::path& path) {
  // Our own parser (opencv_yaml.h): cv::FileStorage hung 14 s on a mangled header (issue 26).
  const OpencvYamlDocument document = read_opencv_yaml(path);
  const OpencvYamlNode root = document.root();
  std::vector<Camera> cameras;
  const auto list = root.find("cameras");
  if (!list) {
    cameras.push_back(opencv_camera(root, root.where(), path.stem().string()));
    return cameras;
  }
  if (!list->is_sequence() || list->children().empty())
    bad(list->where(), "key \"cameras\" must be a sequence of cameras, one \"-\" item each");
  const std::vector<OpencvYamlNode> items = list->children();
  std::set<std::string> names;
  for (std::size_t i = 0; i < items.size(); ++i) {
    const std::string where = fmt::format("{}: cameras[{}]", items[i].where(), i);
    if (!items[i].is_map()) bad(where, "expected a camera's keys (name, image_width, …) below its \"-\"");
    cameras.push_back(opencv_camera(items[i], where, ""));
    if (!names.insert(cameras.back().name).second)
      bad(where, fmt::format("camera name \"{}\" repeats", cameras.back().name));
  }
  return cameras;
}

void write_opencv_cameras(const std::vector<Camera>& cameras, const std::filesystem::path& path) {
  write_atomically(path, [&](const std::filesystem::path& temporary) {
    cv::FileStorage storage(temporary.string(), cv::FileStorage::WRITE);
    if (!storage.isOpened()) throw Error(ErrorCode::kFileWrite, temporary.string() + ": cannot be written");
    storage << "cameras"
            << "[";
    for (const Camera& c : cameras) {
      const cv::Mat k = (cv::Mat_<double>(3, 3) << c.fx, 0, c.cx, 0, c.fy, c.cy, 0, 0, 1);
      const cv::Mat d = (cv::Mat_<double>(1, 5) << c.k1, c.k2, 0, 0, 0);
      cv::Mat r(3, 3, CV_64F), t(3, 1, CV_64F);
      for (int i = 0; i < 9; ++i)
        r.at<double>(i / 3, i % 3) = c.rotation[i];
      for (int i = 0; i < 3; ++i)
        t.at<double>(i, 0) = c.translation[i];
      storage << "{"
              << "name" << c.name << "image_width" << c.width << "image_height" << c.height << "camera_matrix"
              << k << "distortion_coefficients" << d << "rotation_matrix" << r << "tvec" << t << "}";
    }
    storage << "]";
    storage.release();
  });
}

image::Map undistort_image(const image::Map& image, const Camera& camera, int nthreads) {
  image::Map out(image.width(), image.height(), image.channel_names(),
                 std::numeric_limits<float>::quiet_NaN());
  out.set_color_space(image.color_space());
  out.set_unit(image.unit());
  const int channels = image.channels();
  parallel_chunks(image.height(), 8, nthreads, [&](int begin, int end) {
    std::vector<float> value(channels);
    for (int y = begin; y < end; ++y) {
      for (int x = 0; x < image.width(); ++x) {
        const auto d = camera.distort((x - camera.cx) / camera.fx, (y - camera.cy) / camera.fy);
        if (detail::sample_bilinear(image, camera.fx * d[0] + camera.cx, camera.fy * d[1] + camera.cy,
                                    value.data())) {
          for (int c = 0; c < channels; ++c)
            out.at(x, y, c) = value[c];
        }
      }
    }
  });
  return out;
}

}  // namespace perfuse::capture
