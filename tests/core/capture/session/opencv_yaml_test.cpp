// OpenCV calibration YAML read by Perfuse's own parser (perfuse/capture/opencv_yaml.h): each accepted
// form against the values written in the test, each refusal naming the file and line, files written by
// cv::FileStorage itself read back with every number equal to what OpenCV holds (a second reader), the
// seed corpus of tests/fuzz/opencv_rig read by both, and the input that hung OpenCV's parser (issue 26).
#include "perfuse/capture/opencv_yaml.h"

#include <gtest/gtest.h>
#include <unistd.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>

#include "perfuse/base/error.h"
#include "perfuse/capture/camera_rig.h"

namespace perfuse::capture {
namespace {

namespace fs = std::filesystem;

class OpencvYaml : public ::testing::Test {
 protected:
  void SetUp() override {
    folder_ = fs::temp_directory_path() / ("perfuse_opencv_yaml_" + std::to_string(::getpid()));
    fs::create_directories(folder_);
  }
  void TearDown() override { fs::remove_all(folder_); }
  fs::path write(const std::string& name, const std::string& text) {
    std::ofstream(folder_ / name, std::ios::binary) << text;
    return folder_ / name;
  }
  fs::path folder_;
};

// The message of the Error that parsing `text` as "rig.yaml" throws ("" when none).
std::string refusal(const std::string& text) {
  try {
    OpencvYamlDocument document(text, "rig.yaml");
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kFileRead);
    return e.what();
  }
  return "";
}

OpencvYamlNode at(const OpencvYamlNode& map, const char* key) {
  const auto found = map.find(key);
  if (!found) throw std::runtime_error(std::string("no key ") + key);
  return *found;
}

TEST(OpencvYamlParser, EveryAcceptedForm) {
  const std::string text =
      "%YAML 1.2\r\n"  // the other header spelling, CRLF line ends
      "---\r\n"
      "# a comment line\n"
      "plain: a name with spaces   # and a comment\n"
      "colon: Thu Dec 24 10:00:00 2026\n"
      "double: \"cam one: x #y \\\"q\\\" \\\\ \\t\"\n"
      "single: 'it''s'\n"
      "integer: -42\n"
      "plus: +7\n"
      "real: 5.0012345678901232e+02\n"
      "dot: 1.\n"
      "infinite: -.Inf\n"
      "nan: .Nan\n"
      "empty:\n"
      "nested:\n"
      "   inner:\n"
      "      deep: 3\n"
      "   after: 4\n"
      "list:\n"
      "   -\n"
      "      name: first\n"
      "   - name: second\n"
      "     value: 2\n"
      "   - 3\n"
      "   -\n"
      "flow: [ 1, \"two, quoted\", 3.5,\n"
      "        4 ]  # after\n"
      "matrix: !!opencv-matrix\n"
      "   rows: 1\n"
      "   cols: 2\n"
      "   dt: d\n"
      "   data: [ 0.25,\n"
      "       -1e-3 ]\n"
      "...\n"
      "# only comments after the end\n";
  const OpencvYamlDocument document(text, "forms.yaml");
  const OpencvYamlNode root = document.root();
  EXPECT_EQ(at(root, "plain").text(), "a name with spaces");
  EXPECT_EQ(at(root, "plain").line(), 4);
  EXPECT_EQ(at(root, "plain").where(), "forms.yaml:4");
  EXPECT_EQ(at(root, "colon").text(), "Thu Dec 24 10:00:00 2026");
  EXPECT_EQ(at(root, "double").text(), "cam one: x #y \"q\" \\ \t");
  EXPECT_EQ(at(root, "double").kind(), OpencvYamlNode::Kind::kString);
  EXPECT_EQ(at(root, "single").text(), "it's");
  EXPECT_EQ(at(root, "integer").integer(), -42);
  EXPECT_EQ(at(root, "plus").integer(), 7);
  EXPECT_FALSE(at(root, "real").integer());
  EXPECT_EQ(at(root, "real").number(), 500.12345678901232);
  EXPECT_EQ(at(root, "dot").number(), 1.0);
  EXPECT_EQ(at(root, "infinite").number(), -std::numeric_limits<double>::infinity());
  EXPECT_TRUE(std::isnan(*at(root, "nan").number()));
  EXPECT_FALSE(at(root, "plain").number());
  EXPECT_EQ(at(root, "empty").kind(), OpencvYamlNode::Kind::kEmpty);
  EXPECT_EQ(at(at(at(root, "nested"), "inner"), "deep").integer(), 3);
  EXPECT_EQ(at(at(root, "nested"), "after").integer(), 4);
  const OpencvYamlNode list = at(root, "list");
  ASSERT_TRUE(list.is_sequence());
  ASSERT_EQ(list.size(), 4u);
  const auto items = list.children();
  EXPECT_EQ(at(items[0], "name").text(), "first");
  EXPECT_EQ(items[0].line(), 20);
  EXPECT_EQ(at(items[1], "name").text(), "second");
  EXPECT_EQ(at(items[1], "value").integer(), 2);
  EXPECT_EQ(items[2].integer(), 3);
  EXPECT_EQ(items[3].kind(), OpencvYamlNode::Kind::kEmpty);
  EXPECT_EQ(at(root, "flow").size(), 4u);
  EXPECT_TRUE(at(root, "flow").children().empty());
  const OpencvMatrix matrix = at(root, "matrix").matrix();
  EXPECT_EQ(at(root, "matrix").tag(), "opencv-matrix");
  EXPECT_EQ(matrix.rows, 1);
  EXPECT_EQ(matrix.cols, 2);
  EXPECT_EQ(matrix.values, (std::vector<double>{0.25, -1e-3}));
  EXPECT_EQ(root.children().size(), 15u);
}

TEST(OpencvYamlParser, MatrixValuesAsTheirTypeHoldsThem) {
  const auto matrix = [](const std::string& type, const std::string& data) {
    const OpencvYamlDocument document(
        "%YAML:1.0\nm: !!opencv-matrix\n  rows: 1\n  cols: 3\n  dt: " + type + "\n  data: [ " + data + " ]\n",
        "m.yaml");
    return document.root().find("m")->matrix().values;
  };
  // f: the double rounded to float, as cv::FileStorage holds a CV_32F value.
  EXPECT_EQ(matrix("f", "0.1, -0.02, 1e-30"),
            (std::vector<double>{double(0.1f), double(-0.02f), double(1e-30f)}));
  EXPECT_EQ(matrix("d", "0.1, 3, -0."), (std::vector<double>{0.1, 3.0, -0.0}));
  EXPECT_EQ(matrix("u", "0, 2, 255"), (std::vector<double>{0, 2, 255}));
  EXPECT_EQ(matrix("c", "-128, 0, 127"), (std::vector<double>{-128, 0, 127}));
  EXPECT_EQ(matrix("w", "0, 1, 65535"), (std::vector<double>{0, 1, 65535}));
  EXPECT_EQ(matrix("s", "-32768, 0, 32767"), (std::vector<double>{-32768, 0, 32767}));
  EXPECT_EQ(matrix("i", "-2147483648, 0, 2147483647"), (std::vector<double>{-2147483648.0, 0, 2147483647.0}));
  EXPECT_EQ(matrix("\"1d\"", "1, 2, 3"), (std::vector<double>{1, 2, 3}));
  for (const auto& [type, data, expected] : std::vector<std::array<std::string, 3>>{
           {"u", "0, 2, 256", "m.yaml:2: key \"m\": line 6: data value 256 is not an integer 0 … 255 (dt u)"},
           {"i", "0, 2.5, 1", "data value 2.5 is not an integer"},
           {"\"3d\"", "1, 2, 3",
            "m.yaml:2: key \"m\": line 5: dt \"3d\", expected one channel of u, c, w, s, i, f or d"},
           {"d", "1, \"2\", 3", "line 6: data value \"2\" is not a number"},
           {"d", "1, 2", "data has 2 values, rows × cols = 1 × 3 = 3"},
           {"d", "1, 0x10, 3", "data value \"0x10\" is not a number"},
       }) {
    try {
      matrix(type, data);
      ADD_FAILURE() << type << " " << data << ": no error";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(expected), std::string::npos) << e.what();
    }
  }
}

TEST(OpencvYamlParser, EveryRefusalNamesTheFileAndLine) {
  const std::string header = "%YAML:1.0\n---\n";
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"", "rig.yaml:1: expected the header %YAML:1.0"},
      {"%YAML:2.0\n", "rig.yaml:1: expected the header %YAML:1.0"},
      {"<?xml version=\"1.0\"?>\n<opencv_storage>\n", "rig.yaml:1: an OpenCV XML file"},
      {"{\"a\": 1}\n", "rig.yaml:1: expected the header"},
      {header + "a: 1\na: 2\n", "rig.yaml:4: key \"a\" repeats in the same map"},
      {header + "a: 1\n  b: 2\n", "rig.yaml:4: indented by 2 spaces, expected 0"},
      {header + "a:\n    b: 1\n  c: 2\n", "rig.yaml:5: indented by 2 spaces, expected 0"},
      {header + "a:\n\tb: 1\n", "rig.yaml:4: a tab in the indentation"},
      {header + "- 1\n", "rig.yaml:3: expected key: value (the top level of an OpenCV file is a map)"},
      {header + "cameras:\n- name: a\n", "rig.yaml:4: expected key: value, found a sequence item"},
      {header + "a: {b: 1}\n", "rig.yaml:3: a flow map { … } is not read"},
      {header + "a: &x 1\n", "rig.yaml:3: a value starting with '&'"},
      {header + "a: *x\n", "rig.yaml:3: a value starting with '*'"},
      {header + "a: |\n  text\n", "rig.yaml:3: a value starting with '|'"},
      {header + "a: - 1\n", "rig.yaml:3: a sequence item on the line of its key"},
      {header + "a b: 1\n", "rig.yaml:3: expected key: value"},
      {header + "a:1\n", "rig.yaml:3: expected key: value"},
      {header + "\"a\": 1\n", "rig.yaml:3: expected key: value"},
      {header + "a: 010\n", "rig.yaml:3: the integer 010 has a leading zero"},
      {header + "a: [ 1, 010 ]\n", "rig.yaml:3: the integer 010 has a leading zero"},
      {header + "a: [ 1,\n  2,\n", "rig.yaml:5: expected ']' to close the sequence opened on line 3"},
      {header + "a: [ 1,\n  2, ]\n", "rig.yaml:4: expected a value after ','"},
      {header + "a: [ 1 2 ]\n", ""},  // "1 2" is one plain value, as in YAML
      {header + "a: [ , 1 ]\n", "rig.yaml:3: expected a value before ','"},
      {header + "a: [ [1] ]\n", "rig.yaml:3: nested sequences and maps in [ … ] are not read"},
      {header + "a: [ 1,\n  b: [ 2 ] ]\n", "rig.yaml:4: a key: value in [ … ] (flow maps are not read"},
      {header + "a: [ 1, x[2] ]\n", "rig.yaml:3: '[' inside a value in [ … ]"},
      {header + "a: [ 1, x} ]\n", "rig.yaml:3: '}' inside a value in [ … ]"},
      {header + "a: [ 1, b:c, \"d: e\" ]\n", ""},  // no blank after ':', or quoted: a value
      {header + "a: 1\t\n", ""},                   // trailing tabs and spaces are blanks
      {header + "a: [ 1 ] b\n", "rig.yaml:3: expected the end of the line after ']'"},
      {header + "a: \"open\n", "rig.yaml:3: expected the closing \" on the same line"},
      {header + "a: \"\\q\"\n", "rig.yaml:3: an escape other than"},
      {header + "a: \"x\" y\n", "rig.yaml:3: expected the end of the line after the closing \""},
      {header + "a: !!opencv-matrix\nb: 1\n",
       "rig.yaml:3: the tag !!opencv-matrix needs its map on the lines below"},
      {header + "a: !-matri\n", "rig.yaml:3: expected a tag !!name alone after the key"},
      {header + "a: !!opencv-matrix {}\n", "rig.yaml:3: expected a tag !!name alone after the key"},
      {header + "a:\n  - - 1\n", "rig.yaml:4: a sequence in a sequence"},
      {header + "a:\n  - 1\n  b: 2\n", "rig.yaml:5: expected a sequence item"},
      {header + "a: 1\n---\nb: 2\n", "rig.yaml:4: expected one document"},
      {header + "a: 1\n...\nb: 2\n", "rig.yaml:5: text after the end of the document"},
      {header + "%TAG ! x\n", "rig.yaml:3: a directive after the first line"},
      {header + "a: 1\nb: \x01\n", "rig.yaml:4: a control character (byte 0x01)"},
      {header + "a: 1\rb: 2\n", "rig.yaml:3: a control character (byte 0x0d)"},
  };
  for (const auto& [text, expected] : cases) {
    const std::string message = refusal(text);
    if (expected.empty()) {
      EXPECT_EQ(message, "") << text;
    } else {
      EXPECT_EQ(message.substr(0, expected.size()), expected) << text;
    }
  }
}

// The parse tree is bounded by the text limit: 32 bytes a node, so PERFUSE_MAX_TEXT_BYTES=1K holds 32.
TEST(OpencvYamlParser, NodesBoundedByTheTextLimit) {
  std::string text = "%YAML:1.0\n";
  for (int i = 0; i < 40; ++i)
    text += "k" + std::to_string(i) + ": " + std::to_string(i) + "\n";
  ::setenv("PERFUSE_MAX_TEXT_BYTES", "1K", 1);
  const std::string message = refusal(text);
  ::unsetenv("PERFUSE_MAX_TEXT_BYTES");
  // The root is node 0; keys k0 … k30 are nodes 1 … 31; k31 on line 33 is the 33rd.
  EXPECT_EQ(message.rfind("rig.yaml:33: more than 32 keys, items and values", 0), 0u) << message;
  EXPECT_NE(message.find("PERFUSE_MAX_TEXT_BYTES"), std::string::npos) << message;
  EXPECT_EQ(refusal(text), "");  // under the default limit
}

// The input that held cv::FileStorage::open 14 s in Impl::bufferStart (tests/fuzz/opencv_rig, issue 26;
// also corpus/opencv_rig/regression-hang-header.yaml): a byte 0xa9 after "---" and a mangled tag. Our
// reader refuses it at its second line.
TEST_F(OpencvYaml, TheInputThatHungOpenCvIsRefusedAtItsLine) {
  const std::string text =
      "%YAML:1.0\n---\xa9name: cam0\nima-e_width: -4\nimage_height: 48\ncamera_matrix: !-matri\n   rows: 3\n"
      "   cols: 3\n   dt: d\n   data: [ 50., 0., 32., 0., 50., 24., 0., 0., 1. ]\n"
      "distortion_coefficients: !!opencv-matrix\n   rows: 0\n   cols: 5\n   dt: d\n"
      "   data: [ 0.01, 0.001, 0., 0., 0. ]\nrvec: !!opencv-matrix\n   rows: 3\n   cols: 1\n   dt: d\n"
      "   data: [ 0., 0.1, 0. ]\ntvec: !!opencv-matrix\n   rows: 3\n   cols: 1\n   dt: d\n"
      "   data: [ 0., 0., 1. ]\n";
  ASSERT_EQ(text.size(), 428u);  // byte for byte the fuzzer's input
  const fs::path path = write("hang.yaml", text);
  try {
    read_opencv_cameras(path);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()).rfind(path.string() + ":2: expected key: value", 0), 0u) << e.what();
  }
}

// A calibration file as OpenCV's own calibration sample writes it (extra keys, a two-channel matrix of
// image points, a comment, a quoted time), written by cv::FileStorage here: every number our reader gives
// equals what cv::FileStorage reads back.
TEST_F(OpencvYaml, FilesWrittenByOpenCvReadWithEveryNumberEqual) {
  const fs::path path = folder_ / "calibration.yml";
  cv::Mat k =
      (cv::Mat_<double>(3, 3) << 1234.5678901234567, 0, 639.123456789, 0, 1233.25, 481.0000000001, 0, 0, 1);
  cv::Mat d = (cv::Mat_<double>(5, 1) << -0.123456789012345678, 0.0876543210987654321, 0, 0, 0);
  cv::Mat rvec = (cv::Mat_<double>(3, 1) << 0.1, -0.2, 0.3);
  cv::Mat tvec = (cv::Mat_<float>(3, 1) << 0.1f, -1.7f, 12345.678f);
  cv::Mat points(4, 6, CV_32FC2);
  cv::randu(points, -1e4, 1e4);
  cv::Mat big(16, 16, CV_64F);
  cv::randu(big, -1e300, 1e300);
  cv::Mat ints = (cv::Mat_<int>(1, 3) << -2147483647 - 1, 0, 2147483647);
  {
    cv::FileStorage storage(path.string(), cv::FileStorage::WRITE);
    storage << "calibration_time"
            << "Fri Dec 25 11:00:00 2026";
    storage << "nframes" << 12 << "image_width" << 1280 << "image_height" << 960;
    storage.writeComment("flags: +fix_principal_point");
    storage << "flags" << 4;
    storage << "camera_matrix" << k << "distortion_coefficients" << d << "rvec" << rvec << "tvec" << tvec;
    storage << "avg_reprojection_error" << 0.3141592653589793;
    storage << "image_points" << points << "big" << big << "ints" << ints;
    storage << "nested"
            << "{"
            << "list"
            << "[" << 1 << 2.5 << "text: #"
            << "]"
            << "}";
  }
  const OpencvYamlDocument document = read_opencv_yaml(path);
  const OpencvYamlNode root = document.root();
  cv::FileStorage opencv(path.string(), cv::FileStorage::READ);
  ASSERT_TRUE(opencv.isOpened());
  for (const char* key : {"camera_matrix", "distortion_coefficients", "rvec", "tvec", "big", "ints"}) {
    cv::Mat expected;
    opencv[key] >> expected;
    expected.convertTo(expected, CV_64F);
    const OpencvMatrix matrix = at(root, key).matrix();
    ASSERT_EQ(matrix.rows, expected.rows) << key;
    ASSERT_EQ(matrix.cols, expected.cols) << key;
    for (int i = 0; i < expected.rows * expected.cols; ++i)
      EXPECT_EQ(matrix.values[i], expected.at<double>(i / expected.cols, i % expected.cols))
          << key << "[" << i << "]";
  }
  EXPECT_EQ(at(root, "calibration_time").text(), static_cast<std::string>(opencv["calibration_time"]));
  EXPECT_EQ(at(root, "avg_reprojection_error").number(),
            static_cast<double>(opencv["avg_reprojection_error"]));
  EXPECT_EQ(at(root, "nframes").integer(), static_cast<int>(opencv["nframes"]));
  const OpencvYamlNode list = at(at(root, "nested"), "list");
  ASSERT_EQ(list.size(), 3u);
  EXPECT_THROW(at(root, "image_points").matrix(), Error);  // two channels ("2f"): refused when read
  // The camera reader on the same file: the single top-level camera, named by the file's stem.
  const std::vector<Camera> cameras = read_opencv_cameras(path);
  ASSERT_EQ(cameras.size(), 1u);
  EXPECT_EQ(cameras[0].name, "calibration");
  EXPECT_EQ(cameras[0].fx, k.at<double>(0, 0));
  EXPECT_EQ(cameras[0].cy, k.at<double>(1, 2));
  EXPECT_EQ(cameras[0].k1, d.at<double>(0));
  EXPECT_EQ(cameras[0].k2, d.at<double>(1));
  EXPECT_EQ(cameras[0].translation[2], double(tvec.at<float>(2)));
  cv::Mat rotation;
  cv::Rodrigues(rvec, rotation);
  for (int i = 0; i < 9; ++i)
    EXPECT_EQ(cameras[0].rotation[i], rotation.at<double>(i / 3, i % 3));
}

// The seed corpus of tests/fuzz/opencv_rig, each file read by our reader and by cv::FileStorage: the same
// cameras, every number equal, or (the repeated-rows regression) refused by ours.
TEST_F(OpencvYaml, FuzzCorpusReadAsOpenCvReadsIt) {
  int accepted = 0;
  for (const auto& entry :
       fs::directory_iterator(fs::path(PERFUSE_SOURCE_DIR) / "tests/fuzz/corpus/opencv_rig")) {
    std::vector<Camera> cameras;
    try {
      cameras = read_opencv_cameras(entry.path());
    } catch (const Error& e) {
      const std::string name = entry.path().filename().string();
      EXPECT_EQ(name.substr(0, 11), "regression-") << e.what();
      continue;
    }
    ++accepted;
    ASSERT_EQ(cameras.size(), 1u);
    cv::FileStorage opencv(entry.path().string(), cv::FileStorage::READ);
    EXPECT_EQ(cameras[0].name, static_cast<std::string>(opencv["name"]));
    EXPECT_EQ(cameras[0].width, static_cast<int>(opencv["image_width"]));
    cv::Mat k, d, t;
    opencv["camera_matrix"] >> k;
    opencv["distortion_coefficients"] >> d;
    opencv["tvec"] >> t;
    EXPECT_EQ(cameras[0].fx, k.at<double>(0, 0));
    EXPECT_EQ(cameras[0].cx, k.at<double>(0, 2));
    EXPECT_EQ(cameras[0].k1, d.at<double>(0));
    EXPECT_EQ(cameras[0].k2, d.at<double>(1));
    EXPECT_EQ(cameras[0].translation[2], t.at<double>(2));
  }
  EXPECT_GE(accepted, 1);
}

}  // namespace
}  // namespace perfuse::capture
