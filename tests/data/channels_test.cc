// The channel registry against channel_matrix: every listed channel resolves, its width and
// column names agree with the matrix built from a real dataset, and bad names name the field.
#include "rcnav/data/channels.h"

#include <gtest/gtest.h>

#include <set>

#include "rcnav/core/error.h"
#include "rcnav/data/preprocess.h"

namespace rcnav::data {
namespace {

Dataset three_rows() {
  Dataset d;
  d.environment = "test";
  for (int t = 0; t < 3; ++t) {
    for (int j = 0; j < kSensors; ++j) {
      d.distance.push_back(0.5 + 0.01 * j);
      d.colour.push_back(0.25);
      d.contact.push_back(0.0);
    }
    d.actuator.push_back(1.0 * t);
    d.x.push_back(10.0 * t);
    d.y.push_back(5.0 * t);
    d.heading.push_back(0.1 * t);
    d.location.push_back(t - 1);
    d.target.push_back(t == 2 ? 1 : -1);
    d.episode.push_back(0);
  }
  return d;
}

ChannelMatrixOptions options() {
  ChannelMatrixOptions o;
  o.pose = PoseTransform::from_box(0, 100, 0, 50);
  o.num_locations = 4;
  o.num_targets = 3;
  return o;
}

TEST(Channels, NamesAreUniqueAndEveryOneResolvesToItself) {
  std::set<std::string> seen;
  for (const Channel& c : channels()) {
    EXPECT_TRUE(seen.insert(c.name).second) << c.name;
    int s = 7;
    EXPECT_EQ(find_channel(c.name, &s), &c);
    EXPECT_EQ(s, -1);
  }
  EXPECT_EQ(channels().size(), 18u);
}

TEST(Channels, PerSensorForms) {
  int s = -1;
  const Channel* c = find_channel("colour_16", &s);
  ASSERT_NE(c, nullptr);
  EXPECT_EQ(c->id, ChannelId::kColour);
  EXPECT_EQ(s, 16);
  EXPECT_EQ(find_channel("colour_17"), nullptr);
  EXPECT_EQ(find_channel("colour_"), nullptr);
  EXPECT_EQ(find_channel("colour_1x"), nullptr);
  EXPECT_EQ(find_channel("x_0"), nullptr);  // not a per-sensor channel
  EXPECT_EQ(find_channel("nothing"), nullptr);
}

TEST(Channels, WidthsAndColumnNamesMatchTheMatrix) {
  const Dataset d = three_rows();
  const ChannelMatrixOptions o = options();
  for (const Channel& c : channels()) {
    const std::vector<std::string> names = channel_columns({c.name}, o);
    const ChannelMatrix m = channel_matrix(d, {c.name}, o);
    EXPECT_EQ(names, m.column_names) << c.name;
    const std::size_t want = c.width > 0 ? static_cast<std::size_t>(c.width)
                             : c.id == ChannelId::kLocationOneHot ? 4u : 3u;
    EXPECT_EQ(m.cols, want) << c.name;
    if (c.normalised)
      for (double v : m.data) EXPECT_TRUE(v >= -1.0 && v <= 1.0) << c.name << " " << v;
  }
}

TEST(Channels, ColumnsOfAListAndItsErrors) {
  const ChannelMatrixOptions o = options();
  EXPECT_EQ(channel_columns({"distance_3", "pose_norm"}, o),
            (std::vector<std::string>{"distance_3", "x_norm", "y_norm", "heading_norm"}));
  try {
    channel_columns({"x_norm", "speed"}, o);
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.field(), "channels[1]");
    EXPECT_NE(e.message().find("speed"), std::string::npos);
  }
  ChannelMatrixOptions no_pose;
  no_pose.num_targets = 2;
  try {
    channel_columns({"y_norm"}, no_pose);
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.field(), "channels[0]");
  }
  try {
    channel_columns({"location_onehot"}, no_pose);  // width unknown without data
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.field(), "channels[0]");
  }
  EXPECT_EQ(channel_columns({"target_onehot"}, no_pose).size(), 2u);
}

}  // namespace
}  // namespace rcnav::data
