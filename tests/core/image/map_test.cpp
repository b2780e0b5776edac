#include "perfuse/image/map.h"

#include <gtest/gtest.h>

#include "perfuse/base/error.h"

using perfuse::ErrorCode;
using perfuse::image::Map;
using perfuse::image::Roi;

namespace {

// Pixel value that encodes its own coordinates, so every index can be checked.
float code(int x, int y, int c) {
  return float(x + 100 * y + 10000 * c);
}

Map coded_map(int width, int height, std::vector<std::string> names) {
  Map map(width, height, std::move(names));
  for (int c = 0; c < map.channels(); ++c)
    for (int y = 0; y < height; ++y)
      for (int x = 0; x < width; ++x)
        map.at(x, y, c) = code(x, y, c);
  return map;
}

ErrorCode code_of(const std::function<void()>& body) {
  try {
    body();
  } catch (const perfuse::Error& error) {
    return error.code();
  }
  return ErrorCode::kInternal;
}

TEST(Map, PlanarLayoutMatchesTheDocumentedFormula) {
  const Map map = coded_map(7, 5, {"R", "G", "B"});
  ASSERT_EQ(map.pixel_count(), 35u);
  for (int c = 0; c < 3; ++c)
    for (int y = 0; y < 5; ++y)
      for (int x = 0; x < 7; ++x)
        ASSERT_EQ(map.data()[(c * 5 + y) * 7 + x], code(x, y, c));
  EXPECT_EQ(map.plane(2), map.data() + 2 * 35);
}

TEST(Map, RejectsBadShapesAndNames) {
  EXPECT_EQ(code_of([] { Map(0, 4, {"Y"}); }), ErrorCode::kInvalidArgument);
  EXPECT_EQ(code_of([] { Map(4, 4, {}); }), ErrorCode::kInvalidArgument);
  EXPECT_EQ(code_of([] { Map(4, 4, {"R", "R"}); }), ErrorCode::kInvalidArgument);
  EXPECT_EQ(code_of([] { Map(4, 4, {""}); }), ErrorCode::kInvalidArgument);
}

TEST(Map, UnknownChannelIsNamedWithTheAvailableOnes) {
  const Map map(2, 2, {"melanin", "haemoglobin"});
  EXPECT_EQ(map.channel("haemoglobin"), 1);
  EXPECT_EQ(map.find_channel("shading"), -1);
  try {
    map.channel("shading");
    FAIL();
  } catch (const perfuse::Error& error) {
    EXPECT_EQ(error.code(), ErrorCode::kChannelNotFound);
    EXPECT_STREQ(error.what(), "no channel \"shading\" (the map has: melanin, haemoglobin)");
  }
}

TEST(Map, ViewsAddressTheRegionWithoutCopying) {
  Map map = coded_map(10, 8, {"R", "G"});
  const Roi roi{3, 9, 2, 6};
  perfuse::image::MapView view = map.view(roi);
  EXPECT_EQ(view.width(), 6);
  EXPECT_EQ(view.height(), 4);
  EXPECT_EQ(view.at(0, 0, 1), code(3, 2, 1));
  EXPECT_EQ(view.at(5, 3, 0), code(8, 5, 0));
  view.at(1, 1, 0) = -1.0f;  // writes through
  EXPECT_EQ(map.at(4, 3, 0), -1.0f);
  const auto inner = view.sub(Roi{1, 3, 1, 2});
  EXPECT_EQ(inner.at(1, 0, 1), code(5, 3, 1));
  EXPECT_EQ(code_of([&] { map.view(Roi{0, 11, 0, 2}); }), ErrorCode::kInvalidArgument);
}

TEST(Map, CropAndSelectKeepTagsAndValues) {
  Map map = coded_map(6, 4, {"R", "G", "B"});
  map.set_color_space("ACEScg");
  map.set_unit("relative");
  const Map cropped = map.crop(Roi{2, 5, 1, 4});
  EXPECT_EQ(cropped.width(), 3);
  EXPECT_EQ(cropped.at(0, 0, 2), code(2, 1, 2));
  EXPECT_EQ(cropped.color_space(), "ACEScg");
  const Map selected = map.select_channels({"B", "R"});
  EXPECT_EQ(selected.channel_names(), (std::vector<std::string>{"B", "R"}));
  EXPECT_EQ(selected.at(5, 3, 0), code(5, 3, 2));
  EXPECT_EQ(selected.at(5, 3, 1), code(5, 3, 0));
  EXPECT_EQ(selected.unit(), "relative");
}

}  // namespace
