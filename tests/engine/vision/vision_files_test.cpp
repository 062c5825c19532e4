// The inputs of kvp vision: camera files, vision configurations and frames.
// Each mistake is an error that names the field or the file, never a crash.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "core/error.h"
#include "vision/camera.h"
#include "vision/config.h"
#include "vision/frame.h"

namespace kvp::vision {
namespace {

namespace fs = std::filesystem;

const char* kCamera = R"({"width": 640, "height": 480, "fx": 310.8, "fy": 350.8, "cx": 319.5, "cy": 239.5,
  "depth_scale": 0.001, "pose": {"position": [0, 0.1, 2.4], "orientation": [1, 0, 0, 0]}})";

std::string withField(const std::string& field, const std::string& value) {
  auto j = nlohmann::json::parse(kCamera);
  j[field] = nlohmann::json::parse(value);
  return j.dump();
}

// The error's JSON path and a part of its message.
void expectInvalid(const std::function<void()>& f, const std::string& path, const std::string& needle) {
  try {
    f();
    ADD_FAILURE() << "no error for " << path;
  } catch (const ValidationError& e) {
    EXPECT_EQ(e.where().path, path) << e.what();
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
  }
}

TEST(Camera, ReadsAFileAndProjectsWhatItBackProjects) {
  const Camera c = Camera::fromJson(kCamera, "camera.json");
  EXPECT_EQ(c.width, 640);
  EXPECT_NEAR(c.fovX(), 1.6, 1e-3);
  EXPECT_NEAR(c.fovY(), 1.2, 1e-3);
  // Looking down: the optical axis is the world's -z.
  EXPECT_TRUE(c.rayDirection(c.cx, c.cy).isApprox(Vec3(0, 0, -1), 1e-12));
  const Vec3 p = c.worldPoint(100.25, 400.5, 1.5);
  const auto back = c.project(p);
  ASSERT_TRUE(back);
  EXPECT_NEAR(back->u, 100.25, 1e-9);
  EXPECT_NEAR(back->v, 400.5, 1e-9);
  EXPECT_NEAR(back->depth, 1.5, 1e-12);
  EXPECT_FALSE(c.project(Vec3(0, 0, 3.0)));  // behind it
  // What toJson writes reads back the same.
  const Camera again = Camera::fromJson(c.toJson(), "again.json");
  EXPECT_TRUE(again.pose.isApprox(c.pose, 1e-12));
  EXPECT_EQ(again.fx, c.fx);
  const Camera f = Camera::fromFov(640, 480, 1.6, 1.2, c.pose);
  EXPECT_NEAR(f.fovX(), 1.6, 1e-12);
  EXPECT_NEAR(f.fovY(), 1.2, 1e-12);
}

TEST(Camera, EveryMistakeNamesItsField) {
  auto read = [](const std::string& text) { return [text] { Camera::fromJson(text, "camera.json"); }; };
  expectInvalid(read(withField("fx", "0")), "fx", "outside");
  expectInvalid(read(withField("fx", "\"310\"")), "fx", "expected a number");
  expectInvalid(read(withField("width", "0")), "width", "");
  expectInvalid(read(withField("width", "1000000000")), "width", "");
  {
    auto big = nlohmann::json::parse(kCamera);
    big["width"] = 8192, big["height"] = 8192, big["fx"] = 4000.0, big["fy"] = 4000.0;
    expectInvalid(read(big.dump()), "height", "more than");
  }
  expectInvalid(read(withField("height", "1.5")), "height", "integer");
  expectInvalid(read(withField("depth_scale", "-1")), "depth_scale", "outside");
  expectInvalid(read(withField("depth_scale", "1e300")), "depth_scale", "outside");
  expectInvalid(read(withField("fx", "1e-300")), "fx", "outside");
  expectInvalid(read(withField("cy", "1e200")), "cy", "beyond");
  expectInvalid(read(withField("lens", "1")), "lens", "unknown field");
  expectInvalid(read(withField("pose", R"({"position": [0, 0, 1], "orientation": [1, 1, 0, 0]})")), "pose.orientation",
                "unit quaternion");
  expectInvalid(read(withField("pose", R"({"position": [0, 0]})")), "pose.position", "");
  auto j = nlohmann::json::parse(kCamera);
  j.erase("cy");
  expectInvalid(read(j.dump()), "(document)", "cy");
  EXPECT_THROW(Camera::fromJson("{\"width\": ", "camera.json"), ParseError);
  EXPECT_THROW(Camera::fromFile("/nonexistent/camera.json"), NotFoundError);
}

TEST(VisionConfig, DefaultsAndMistakes) {
  const VisionConfig d = VisionConfig::fromJson("{}", "vision.json");
  EXPECT_EQ(d.liquid_hsv_min[0], 5);
  EXPECT_DOUBLE_EQ(d.full_fraction, 0.35);
  const VisionConfig c = VisionConfig::fromJson(
      R"({"liquid_hsv_min": [0, 50, 50], "liquid_hsv_max": [10, 255, 255], "full_fraction": 0.5})", "vision.json");
  EXPECT_EQ(c.liquid_hsv_max[0], 10);
  EXPECT_DOUBLE_EQ(c.full_fraction, 0.5);
  auto read = [](const std::string& text) { return [text] { VisionConfig::fromJson(text, "vision.json"); }; };
  expectInvalid(read(R"({"liquid_hsv_min": [200, 0, 0]})"), "liquid_hsv_min[0]", "");
  expectInvalid(read(R"({"liquid_hsv_min": [0, 0]})"), "liquid_hsv_min", "[H, S, V]");
  expectInvalid(read(R"({"liquid_hsv_min": [50, 0, 0], "liquid_hsv_max": [40, 255, 255]})"), "liquid_hsv_min[0]",
                "empty");
  expectInvalid(read(R"({"full_fraction": 0})"), "full_fraction", "outside");
  expectInvalid(read(R"({"full_fraction": 1.5})"), "full_fraction", "outside");
  expectInvalid(read(R"({"min_height": 0.5, "max_height": 0.4})"), "max_height", "min_height");
  expectInvalid(read(R"({"cell": 0.0001})"), "cell", "1 mm");
  expectInvalid(read(R"({"colour": 1})"), "colour", "unknown field");
}

TEST(VisionConfig, ReadsYamlAsWellAsJson) {
  const fs::path dir = fs::temp_directory_path() / "kvp_vision_test_config";
  fs::create_directories(dir);
  std::ofstream(dir / "vision.yaml") << "# amber liquid, stricter\nliquid_hsv_min: [8, 120, 60]\nfull_fraction: 0.5\n"
                                        "object_type: bottle\n";
  const VisionConfig c = VisionConfig::fromFile((dir / "vision.yaml").string());
  EXPECT_EQ(c.liquid_hsv_min[0], 8);
  EXPECT_DOUBLE_EQ(c.full_fraction, 0.5);
  EXPECT_EQ(c.object_type, "bottle");
  std::ofstream(dir / "bad.yaml") << "full_fraction: 2\n";
  expectInvalid([&] { VisionConfig::fromFile((dir / "bad.yaml").string()); }, "full_fraction", "outside");
  std::ofstream(dir / "broken.yml") << "liquid_hsv_min: [1, 2\n";
  EXPECT_THROW(VisionConfig::fromFile((dir / "broken.yml").string()), ParseError);
  std::ofstream(dir / "deep.yaml") << std::string(500, '[') << std::string(500, ']') << "\n";
  EXPECT_THROW(VisionConfig::fromFile((dir / "deep.yaml").string()), Error);
}

class FrameFiles : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / "kvp_vision_test_frames";
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  fs::path dir_;
};

TEST_F(FrameFiles, BadFilesAreClearErrors) {
  const Camera c = Camera::fromJson(kCamera, "camera.json");
  Frame good{cv::Mat(480, 640, CV_8UC3, cv::Scalar(10, 20, 30)), cv::Mat(480, 640, CV_16UC1, cv::Scalar(1500))};
  writeFrame(good, path("rgb.png"), path("depth.png"));
  const Frame back = readFrame(path("rgb.png"), path("depth.png"));
  EXPECT_NO_THROW(checkFrame(back, c));
  EXPECT_EQ(back.depth.at<std::uint16_t>(5, 5), 1500);

  EXPECT_THROW(readFrame(path("none.png"), path("depth.png")), NotFoundError);
  std::ofstream(path("junk.png")) << "not an image at all";
  EXPECT_THROW(readFrame(path("junk.png"), path("depth.png")), ValidationError);
  EXPECT_THROW(readFrame(path("rgb.png"), path("junk.png")), ValidationError);
  // A truncated PNG: its header, half its data.
  {
    std::ifstream in(path("rgb.png"), std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    std::ofstream(path("cut.png"), std::ios::binary) << bytes.substr(0, bytes.size() / 2);
  }
  EXPECT_THROW(readFrame(path("cut.png"), path("depth.png")), ValidationError);
  // 8-bit depth is not depth.
  cv::imwrite(path("depth8.png"), cv::Mat(480, 640, CV_8UC1, cv::Scalar(7)));
  try {
    readFrame(path("rgb.png"), path("depth8.png"));
    ADD_FAILURE() << "8-bit depth read";
  } catch (const ValidationError& e) {
    EXPECT_NE(std::string(e.what()).find("16-bit"), std::string::npos) << e.what();
  }
  // A header that claims 100000 x 100000 pixels is refused before anything is decoded.
  {
    std::ifstream in(path("rgb.png"), std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const unsigned char big[8] = {0x00, 0x01, 0x86, 0xA0, 0x00, 0x01, 0x86, 0xA0};
    for (int k = 0; k < 8; ++k) bytes[static_cast<std::size_t>(16 + k)] = static_cast<char>(big[k]);
    std::ofstream(path("huge.png"), std::ios::binary) << bytes;
  }
  try {
    readFrame(path("huge.png"), path("depth.png"));
    ADD_FAILURE() << "a 10-gigapixel header was decoded";
  } catch (const ValidationError& e) {
    EXPECT_NE(std::string(e.what()).find("100000x100000 pixels, more than"), std::string::npos) << e.what();
  }
  // Other formats are not frames.
  cv::imwrite(path("rgb.bmp"), good.rgb);
  try {
    readFrame(path("rgb.bmp"), path("depth.png"));
    ADD_FAILURE() << "a BMP was read";
  } catch (const ValidationError& e) {
    EXPECT_NE(std::string(e.what()).find("not a PNG or JPEG"), std::string::npos) << e.what();
  }
  // JPEG colour images are (their size comes from the SOF marker).
  cv::imwrite(path("rgb.jpg"), good.rgb);
  EXPECT_NO_THROW(checkFrame(readFrame(path("rgb.jpg"), path("depth.png")), c));
  // Sizes that are not the camera's, and a depth image without a reading.
  Frame small{cv::Mat(240, 320, CV_8UC3), cv::Mat(240, 320, CV_16UC1, cv::Scalar(1))};
  EXPECT_THROW(checkFrame(small, c), ValidationError);
  Frame mixed{good.rgb, cv::Mat(240, 320, CV_16UC1, cv::Scalar(1))};
  EXPECT_THROW(checkFrame(mixed, c), ValidationError);
  Frame blank{good.rgb, cv::Mat::zeros(480, 640, CV_16UC1)};
  try {
    checkFrame(blank, c);
    ADD_FAILURE() << "all-zero depth passed";
  } catch (const ValidationError& e) {
    EXPECT_NE(std::string(e.what()).find("no reading"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace kvp::vision
