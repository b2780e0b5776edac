// Tracking by OpenCV's DIS optical flow, composed to frame 0 (docs/science.md §5, thesis §8.2.3).
#include "perfuse/capture/uv_flow.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <fmt/format.h>
#include <opencv2/core.hpp>
#include <opencv2/video/tracking.hpp>

#include "perfuse/base/error.h"
#include "sampling.h"

namespace perfuse::capture {

namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

std::vector<float> tracked_values(const image::Map& map, const std::string& channel) {
  std::vector<float> values(map.pixel_count(), 0.0f);
  if (!channel.empty()) {
    const float* plane = map.plane(map.channel(channel));
    std::copy(plane, plane + map.pixel_count(), values.begin());
    return values;
  }
  for (int c = 0; c < map.channels(); ++c) {
    const float* plane = map.plane(c);
    for (std::size_t i = 0; i < values.size(); ++i)
      values[i] += plane[i] / map.channels();
  }
  return values;
}

cv::Mat grey(const std::vector<float>& values, int width, int height, float low, float high) {
  cv::Mat out(height, width, CV_8UC1);
  const float scale = 255.0f / (high - low);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      const float v = values[std::size_t(y) * width + x];
      out.at<unsigned char>(y, x) =
          std::isnan(v) ? 0 : static_cast<unsigned char>(std::clamp((v - low) * scale, 0.0f, 255.0f) + 0.5f);
    }
  }
  return out;
}

void check_flow(const image::Map& flow, const char* what) {
  if (flow.channels() != 2 || flow.channel_names()[0] != "flow_x" || flow.channel_names()[1] != "flow_y") {
    throw Error(ErrorCode::kChannelNotFound, fmt::format("{}: a flow map has channels flow_x, flow_y", what));
  }
}

}  // namespace

image::Map optical_flow(const image::Map& reference, const image::Map& other, const FlowOptions& options) {
  if (reference.width() != other.width() || reference.height() != other.height()) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("optical_flow: frames are {} × {} and {} × {}, expected one size",
                            reference.width(), reference.height(), other.width(), other.height()));
  }
  const std::vector<float> a = tracked_values(reference, options.channel);
  const std::vector<float> b = tracked_values(other, options.channel);
  float low = options.low, high = options.high;
  if (low == 0 && high == 0) {
    std::vector<float> finite;
    for (float v : a) {
      if (std::isfinite(v)) finite.push_back(v);
    }
    if (finite.empty())
      throw Error(ErrorCode::kInvalidArgument, "optical_flow: the reference frame has no finite texel");
    std::sort(finite.begin(), finite.end());
    low = finite[finite.size() * 5 / 1000];
    high = finite[std::min(finite.size() - 1, finite.size() * 995 / 1000)];
  }
  if (!(high > low)) high = low + 1.0f;
  const cv::Mat grey_a = grey(a, reference.width(), reference.height(), low, high);
  const cv::Mat grey_b = grey(b, other.width(), other.height(), low, high);
  cv::Ptr<cv::DISOpticalFlow> dis = cv::DISOpticalFlow::create(std::clamp(options.preset, 0, 2));
  cv::Mat flow;
  dis->calc(grey_a, grey_b, flow);
  image::Map out(reference.width(), reference.height(), {"flow_x", "flow_y"});
  for (int y = 0; y < flow.rows; ++y) {
    for (int x = 0; x < flow.cols; ++x) {
      const cv::Point2f f = flow.at<cv::Point2f>(y, x);
      out.at(x, y, 0) = f.x, out.at(x, y, 1) = f.y;
    }
  }
  return out;
}

image::Map compose_flow(const image::Map& accumulated, const image::Map& step) {
  check_flow(accumulated, "compose_flow");
  check_flow(step, "compose_flow");
  image::Map out(accumulated.width(), accumulated.height(), {"flow_x", "flow_y"}, kNaN);
  for (int y = 0; y < out.height(); ++y) {
    for (int x = 0; x < out.width(); ++x) {
      const float fx = accumulated.at(x, y, 0), fy = accumulated.at(x, y, 1);
      // Clamp to the frame: DIS extrapolates at borders, and a texel tracked off the map keeps the edge's
      // flow.
      const double sx = std::clamp<double>(x + fx, 0, out.width() - 1);
      const double sy = std::clamp<double>(y + fy, 0, out.height() - 1);
      float f[2];
      if (!detail::sample_bilinear(step, sx, sy, f)) continue;
      out.at(x, y, 0) = fx + f[0], out.at(x, y, 1) = fy + f[1];
    }
  }
  return out;
}

image::Map warp_by_flow(const image::Map& image, const image::Map& flow) {
  check_flow(flow, "warp_by_flow");
  image::Map out(flow.width(), flow.height(), image.channel_names(), kNaN);
  out.set_color_space(image.color_space());
  out.set_unit(image.unit());
  std::vector<float> value(image.channels());
  for (int y = 0; y < out.height(); ++y) {
    for (int x = 0; x < out.width(); ++x) {
      if (!detail::sample_bilinear(image, x + flow.at(x, y, 0), y + flow.at(x, y, 1), value.data())) continue;
      for (int c = 0; c < image.channels(); ++c)
        out.at(x, y, c) = value[c];
    }
  }
  return out;
}

std::vector<image::Map> track_to_first(const std::vector<image::Map>& frames, const FlowOptions& options) {
  std::vector<image::Map> flows;
  if (frames.empty()) return flows;
  flows.emplace_back(frames[0].width(), frames[0].height(), std::vector<std::string>{"flow_x", "flow_y"},
                     0.0f);
  for (std::size_t n = 1; n < frames.size(); ++n) {
    flows.push_back(compose_flow(flows.back(), optical_flow(frames[n - 1], frames[n], options)));
  }
  return flows;
}

}  // namespace perfuse::capture
