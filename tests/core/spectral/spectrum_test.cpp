#include "perfuse/spectral/spectrum.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include "perfuse/spectral/absorption.h"
#include "perfuse/spectral/camera_response.h"
#include "perfuse/spectral/light_spectrum.h"
#include "perfuse/spectral/spectral_table.h"
#include "perfuse/spectral/tristimulus.h"
#include "scratch_folder.h"
#include "spectral_test_util.h"

using namespace perfuse::spectral;
using perfuse::ErrorCode;
using perfuse::testing::error_message;

namespace {

void write_text(const std::filesystem::path& path, const std::string& text) {
  std::ofstream(path) << text;
}

TEST(WavelengthGrid, DefaultIsSpecGridAndParses) {
  const WavelengthGrid grid;
  EXPECT_EQ(grid.size(), 31);
  EXPECT_DOUBLE_EQ(grid.nm(30), 700.0);
  const WavelengthGrid one = WavelengthGrid::parse("400:700:1");
  EXPECT_EQ(one.size(), 301);
  EXPECT_EQ(WavelengthGrid::parse("400:700:5").size(), 61);
  EXPECT_EQ(WavelengthGrid::parse("400:700:2").size(), 151);
}

TEST(WavelengthGrid, RejectsMalformedText) {
  EXPECT_NE(
      error_message([] { WavelengthGrid::parse("400:700"); }).find("wavelengths must be FIRST:LAST:STEP"),
      std::string::npos);
  EXPECT_NE(error_message([] { WavelengthGrid::parse("400:703:10"); }).find("whole number"),
            std::string::npos);
  error_message([] { WavelengthGrid::parse("700:400:10"); });
  error_message([] { WavelengthGrid::parse("400:700:-10"); });
  error_message([] { WavelengthGrid::parse("400:nan:10"); });
}

TEST(Spectrum, ResamplingIsLinearAndExplicit) {
  // A linear function of λ is reproduced exactly by linear resampling.
  const WavelengthGrid coarse(400, 700, 10), fine(405, 695, 5);
  Spectrum s(coarse);
  for (int i = 0; i < coarse.size(); ++i)
    s[i] = 2.0 * coarse.nm(i) - 100;
  const Spectrum r = s.resampled(fine);
  for (int i = 0; i < fine.size(); ++i)
    EXPECT_NEAR(r[i], 2.0 * fine.nm(i) - 100, 1e-9);
  error_message([&] { s.resampled(WavelengthGrid(390, 700, 10)); });
  error_message([&] { s* Spectrum(fine); });
}

TEST(Spectrum, CameraIntegralIsEq36) {
  // Σ R F Δλ for R = 0.5 and F = λ / 100 over 400..700 at 10 nm: 0.5 · 10 · Σλ/100 = 0.05 · 17050.
  const WavelengthGrid grid;
  Spectrum filter(grid);
  for (int i = 0; i < grid.size(); ++i)
    filter[i] = grid.nm(i) / 100;
  EXPECT_NEAR(camera_integral(Spectrum(grid, 0.5), filter), 0.05 * 17050, 1e-9);
}

TEST(Tristimulus, D65ThroughCieObserverGivesD65WhitePoint) {
  // CIE 015:2018 Table T.3: D65 (2°) x = 0.31272, y = 0.32903, from 5 nm data over 380–780 nm.
  const WavelengthGrid grid(380, 780, 5);
  const Spectrum d65 = light_spectrum("D65", grid);
  const auto xy = chromaticity_xy(tristimulus_xyz(Spectrum(grid, 1.0), d65));
  EXPECT_NEAR(xy[0], 0.31272, 5e-5);
  EXPECT_NEAR(xy[1], 0.32903, 5e-5);
  // Illuminant A (2856 K): x = 0.44757, y = 0.40745.
  const auto xy_a = chromaticity_xy(tristimulus_xyz(Spectrum(grid, 1.0), light_spectrum("A", grid)));
  EXPECT_NEAR(xy_a[0], 0.44757, 5e-5);
  EXPECT_NEAR(xy_a[1], 0.40745, 5e-5);
}

TEST(LightSpectrum, BlackbodyMatchesIlluminantA) {
  // CIE A is defined as Planck's law with c2 / T = 1.435e-2 m·K / 2848 K (2856 K at today's c2), 100 at 560
  // nm.
  const WavelengthGrid grid(400, 700, 10);
  const Spectrum a = light_spectrum("A", grid);
  const Spectrum planck = blackbody_spectrum(2848.0 * 1.438776877 / 1.435, grid);
  for (int i = 0; i < grid.size(); ++i)
    EXPECT_NEAR(planck[i] * 100, a[i], 2e-3 * a[i]) << grid.nm(i);
  error_message([&] { light_spectrum("blackbody:-5", grid); });
  error_message([&] { light_spectrum("blackbody:warm", grid); });
  error_message([&] { light_spectrum("D50x", grid); });
}

TEST(Absorption, HaemoglobinFollowsPrahlTable) {
  // Prahl's table at 420 nm: ε_oxy = 480360 cm^-1/M → μa = ln10 · ε · 150/64500 / 10 mm^-1.
  const WavelengthGrid grid(420, 420, 1);
  EXPECT_NEAR(oxyhaemoglobin_absorption_mm_inv(grid)[0], std::log(10.0) * 480360 * 150 / 64500 / 10, 1e-6);
  EXPECT_NEAR(deoxyhaemoglobin_absorption_mm_inv(grid)[0], std::log(10.0) * 407560 * 150 / 64500 / 10, 1e-6);
  // Melanin, baseline: the closed forms of docs/science.md §1 at 500 nm.
  EXPECT_NEAR(eumelanin_absorption_mm_inv(500), 6.6e10 * std::pow(500.0, -3.33), 1e-9);
  EXPECT_NEAR(baseline_absorption_mm_inv(500), 0.0244 + 8.53 * std::exp(-(500.0 - 154) / 66.2), 1e-12);
}

TEST(Absorption, WavelengthsOutsideTheTableAreAnError) {
  const std::string message =
      error_message([] { dermis_absorption_mm_inv(0.02, 0.75, WavelengthGrid(300, 700, 10)); });
  EXPECT_NE(message.find("380"), std::string::npos) << message;
  EXPECT_NE(message.find("haemoglobin"), std::string::npos) << message;
  EXPECT_NE(error_message([] {
              epidermis_absorption_mm_inv(1.3, 0.7, WavelengthGrid());
            }).find("melanin fraction must be in [0, 1], got 1.3"),
            std::string::npos);
  error_message([] { dermis_absorption_mm_inv(std::nan(""), 0.75, WavelengthGrid()); });
}

TEST(SpectralTable, ReadsCsvWithCommentsAndSaysWhenItResamples) {
  perfuse::testing::ScratchFolder scratch;
  const auto path = scratch / "camera.csv";
  write_text(path, "# a camera\nwavelength_nm,R,G,B\n380,0,0,1\n540,0,1,0.5\n700,1,0,0\n800,1,0,0\n");
  const CameraResponse camera = read_camera_response(path, WavelengthGrid(400, 700, 10));
  EXPECT_NEAR(camera.curves[1].at_nm(540), 1.0, 1e-12);
  EXPECT_NEAR(camera.curves[1].at_nm(460), 0.5, 1e-12);
  EXPECT_NE(camera.resampling_note.find("resampled"), std::string::npos);
}

TEST(CameraResponse, ReadsTheCameraJsonOfCalibrate) {
  // The shape `perfuse calibrate` writes (capture::calibration_json): format, wavelengths_nm and the
  // curves R, G, B, with the other members it writes around them.
  perfuse::testing::ScratchFolder scratch;
  const auto path = scratch / "camera.json";
  write_text(path, R"json({"format": "perfuse camera 1", "kind": "camera x light (relative)",
    "grid": "400:700:100", "wavelengths_nm": [400, 500, 600, 700],
    "curves": {"R": [0, 0.1, 0.8, 0.6], "G": [0.1, 0.9, 0.3, 0], "B": [0.7, 0.4, 0, 0]},
    "sigma": {"R": 0.1, "G": 0.1, "B": 0.1}, "patches": [], "warnings": []})json");
  const CameraResponse camera = read_camera_response(path, WavelengthGrid(400, 700, 10));
  EXPECT_NEAR(camera.curves[0].at_nm(600), 0.8, 1e-12);
  EXPECT_NEAR(camera.curves[0].at_nm(650), 0.7, 1e-12);  // halfway between 0.8 and 0.6
  EXPECT_NEAR(camera.curves[1].at_nm(430), 0.1 + 0.3 * 0.8, 1e-12);
  EXPECT_NEAR(camera.curves[2].at_nm(520), 0.4 - 0.2 * 0.4, 1e-12);
  EXPECT_EQ(camera.origin, path.string());
  EXPECT_NE(camera.resampling_note.find("resampled"), std::string::npos);
  // On its own grid: no note.
  EXPECT_EQ(read_camera_response(path, WavelengthGrid(400, 700, 100)).resampling_note, "");
}

TEST(CameraResponse, BadCameraJsonNamesTheFileAndTheProblem) {
  perfuse::testing::ScratchFolder scratch;
  const WavelengthGrid grid;
  const auto check = [&](const char* name, const char* text, const char* expected,
                         ErrorCode code = ErrorCode::kInvalidArgument) {
    const auto path = scratch / name;
    write_text(path, text);
    const std::string message = error_message([&] { read_camera_response(path, grid); }, code);
    EXPECT_NE(message.find(path.string()), std::string::npos) << message;
    EXPECT_NE(message.find(expected), std::string::npos) << message;
  };
  check("broken.json", "{\"format\": ", "not valid JSON", ErrorCode::kFileRead);
  check("other.json", R"({"format": "perfuse chart samples 1"})", "perfuse camera 1");
  check("no_curves.json", R"({"format": "perfuse camera 1", "wavelengths_nm": [400, 700]})", "\"curves\"");
  check("no_b.json", R"({"format": "perfuse camera 1", "wavelengths_nm": [400, 700],
    "curves": {"R": [1, 1], "G": [1, 1]}})",
        "curve B");
  check("short.json", R"({"format": "perfuse camera 1", "wavelengths_nm": [400, 550, 700],
    "curves": {"R": [1, 1, 1], "G": [1, 1], "B": [1, 1, 1]}})",
        "curve G has 2 values for 3 wavelengths");
  check("negative.json", R"({"format": "perfuse camera 1", "wavelengths_nm": [400, 700],
    "curves": {"R": [1, 1], "G": [1, -0.5], "B": [1, 1]}})",
        "curve G entry 2 must be a finite number >= 0");
  check("text.json", R"({"format": "perfuse camera 1", "wavelengths_nm": [400, 700],
    "curves": {"R": [1, "x"], "G": [1, 1], "B": [1, 1]}})",
        "curve R entry 2 must be a number");
  check("order.json", R"({"format": "perfuse camera 1", "wavelengths_nm": [400, 700, 650],
    "curves": {"R": [1, 1, 1], "G": [1, 1, 1], "B": [1, 1, 1]}})",
        "must increase strictly");
  check("narrow.json", R"({"format": "perfuse camera 1", "wavelengths_nm": [450, 700],
    "curves": {"R": [1, 1], "G": [1, 1], "B": [1, 1]}})",
        "does not cover");
  error_message([&] { read_camera_response(scratch / "absent.json", grid); }, ErrorCode::kFileNotFound);
}

TEST(SpectralTable, BadFilesNameTheProblem) {
  perfuse::testing::ScratchFolder scratch;
  const WavelengthGrid grid;
  const auto narrow = scratch / "narrow.csv";
  write_text(narrow, "wavelength_nm,R,G,B\n420,1,1,1\n680,1,1,1\n");
  EXPECT_NE(error_message([&] { read_camera_response(narrow, grid); }).find("does not cover"),
            std::string::npos);
  const auto negative = scratch / "negative.csv";
  write_text(negative, "wavelength_nm,R,G,B\n400,1,-1,1\n700,1,1,1\n");
  EXPECT_NE(error_message([&] { read_camera_response(negative, grid); }).find(":2: G must be >= 0"),
            std::string::npos);
  const auto nan = scratch / "nan.csv";
  write_text(nan, "wavelength_nm,R,G,B\n400,1,nan,1\n700,1,1,1\n");
  EXPECT_NE(error_message([&] { read_camera_response(nan, grid); }).find("finite"), std::string::npos);
  const auto missing = scratch / "two.csv";
  write_text(missing, "wavelength_nm,R,G\n400,1,1\n700,1,1\n");
  EXPECT_NE(error_message([&] { read_camera_response(missing, grid); }).find("no column \"B\""),
            std::string::npos);
  error_message([&] { read_camera_response(scratch / "absent.csv", grid); }, ErrorCode::kFileNotFound);
  const auto light = scratch / "light.csv";
  write_text(light, "wavelength_nm,a,b\n400,1,1\n700,1,1\n");
  EXPECT_NE(error_message([&] { light_spectrum(light.string(), grid); }).find("FILE:COLUMN"),
            std::string::npos);
  EXPECT_NEAR(light_spectrum(light.string() + ":b", grid)[3], 1.0, 1e-12);
}

}  // namespace
