// perfuse/capture/inversion_study.h — the thesis' §3.4.2 and §3.5 experiments on a skin table, end to end
// (docs/science.md §3, docs/inversion.md): what `perfuse evaluate inversion` runs.
//
// On a supersampled synthetic skin image made through the table's own model, camera and light (read from
// the table's metadata, or given): every normalisation × method (with error heatmaps and, for the mesh
// method, the metamerism picture), the dense grid's resolution, and camera effects (bit depth, JPEG,
// gamma mismatch, noise) through one normalisation and method. Writes into out_dir the PNGs and
// inversion_summary.csv (inversion_study_outputs lists them; the caller checks them against its output
// policy first). Errors: a table without the metadata of `perfuse lut build`, an unknown skin parameter:
// perfuse::Error naming the file and the key.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "perfuse/base/progress.h"
#include "perfuse/capture/inversion_evaluation.h"
#include "perfuse/capture/skin_inversion.h"
#include "perfuse/capture/skin_photo_simulation.h"
#include "perfuse/spectral/camera_response.h"
#include "perfuse/spectral/skin_parameters.h"

namespace perfuse::capture {

struct InversionStudyOptions {
  std::string lut;                // skin table EXR of `perfuse lut build`
  std::filesystem::path out_dir;  // exists
  std::string camera, light;      // empty: the table's perfuse:Camera, perfuse:Light
  std::string method = "natural", normalise = "spherical";  // of the camera-effects experiment
  int supersample = 4;  // the synthetic image's cells per table cell, per axis
  int grid = 1024;      // dense inverse nodes per side
  double heatmap_top = 0.01, heatmap_top_camera = 0.25;  // relative error at the heatmaps' top colour
  // The progress bar of the whole study, made by the caller; empty: none.
  std::function<std::unique_ptr<Progress>(const std::string& label, std::int64_t total)> progress;
};

// One inversion of the study: the experiment ("methods", "grid", "camera"), what was inverted how, its
// errors (the per-pixel maps left empty) and wall time.
struct InversionStudyRow {
  std::string experiment;
  Normalisation normalisation = Normalisation::kSpherical;
  InversionMethod method = InversionMethod::kMesh;
  std::string condition;  // "ideal", "grid512", "jpeg70", …
  InversionErrors errors;
  double seconds = 0;
};

struct InversionStudy {
  std::vector<InversionStudyRow> rows;  // in the order run
  std::string csv;                      // inversion_summary.csv as written
  // The camera experiment's errors by effect name (bits16, jpeg50, …), for the verdict.
  std::vector<std::pair<std::string, InversionErrors>> camera_effects;
};

// Every file evaluate_inversion_study writes into `out_dir`.
std::vector<std::filesystem::path> inversion_study_outputs(const std::filesystem::path& out_dir);

// Runs the study (see the top of this file).
InversionStudy evaluate_inversion_study(const InversionStudyOptions& options);

// ---- The fold study (docs/inversion.md, "Where it folds"; `perfuse evaluate folds`) -------------------
//
// Simulated photos (exact Kubelka–Munk per pixel, skin_photo_simulation.h) of truth maps over a melanin
// range (fold_truth_maps), smooth and with fine structure and marks, inverted with each fold choice: the
// dominant sheet, continuity, continuity with the known shading. Writes into out_dir
// fold_errors_{smooth,marks}_{melanin,haemoglobin}.png (before / after heatmaps) and folds_summary.csv
// (fold_study_outputs lists them).

struct FoldStudyOptions {
  spectral::CameraResponse filters;  // camera × light
  std::string camera, light;         // their names, recorded in a table built here
  std::string lut;                   // skin table; empty: built with `lut build`'s defaults
  spectral::SkinParameters skin;     // the simulated photos' skin (and a table built here)
  spectral::WavelengthGrid grid;     // of a table built here
  std::filesystem::path out_dir;     // exists
  int width = 480, height = 360;     // the truth maps' size
  double melanin_range[2] = {0.01, 0.30}, haemoglobin_range[2] = {0.004, 0.09};
  SkinPhotoOptions photo;    // bit depth and noise of the simulated photos
  double heatmap_top = 0.3;  // relative error at the heatmaps' top colour
  // The progress bar of the whole study, made by the caller; empty: none.
  std::function<std::unique_ptr<Progress>(const std::string& label, std::int64_t total)> progress;
};

// One inversion: which truth ("smooth", "marks"), which fold choice ("dominant", "continuity",
// "shading"), the fractions of fold and unresolved pixels, the all-pixel errors (per-pixel maps left
// empty; region_*: the marks') and the inversion's wall time.
struct FoldStudyRow {
  std::string truth, choice;
  double fold_fraction = 0, unresolved_fraction = 0;
  AllPixelErrors errors;
  double invert_seconds = 0;
};

struct FoldStudy {
  std::string lut_name;  // the table inverted through (its path, or what was built)
  std::vector<FoldStudyRow> rows;
  std::string csv;  // folds_summary.csv as written
};

// Every file fold_study writes into `out_dir`.
std::vector<std::filesystem::path> fold_study_outputs(const std::filesystem::path& out_dir);

// Runs the fold study (see above). Errors: a --lut that is not a skin table: perfuse::Error naming it.
FoldStudy fold_study(const FoldStudyOptions& options);

}  // namespace perfuse::capture
