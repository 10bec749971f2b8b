// Tests for rcnav/data/preprocess.h: each step against a plain reference or a closed form.
#include "rcnav/data/preprocess.h"

#include <cmath>
#include <set>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "rcnav/core/context.h"
#include "rcnav/core/error.h"
#include "rcnav/core/rng.h"

namespace rcnav::data {
namespace {

constexpr double kPi = 3.14159265358979323846;

// a dataset with distinct, smooth values in every channel; episodes of the given lengths
Dataset make_dataset(const std::vector<std::size_t>& episode_lengths, std::uint64_t seed = 5) {
  Dataset d;
  d.environment = "test";
  d.seed = seed;
  d.robot = 3;
  std::size_t t = 0;
  for (std::size_t e = 0; e < episode_lengths.size(); ++e) {
    for (std::size_t k = 0; k < episode_lengths[e]; ++k, ++t) {
      for (int j = 0; j < kSensors; ++j) {
        d.distance.push_back(0.5 + 0.4 * std::sin(0.01 * t + j));
        d.colour.push_back(0.3 + 0.2 * std::cos(0.02 * t + 0.5 * j));
        d.contact.push_back(((t / 37 + j) % 5) == 0 ? 1.0 : 0.0);
      }
      d.actuator.push_back(15.0 * std::sin(0.003 * t));
      d.x.push_back(100.0 + 0.7 * t);
      d.y.push_back(50.0 + 20.0 * std::sin(0.001 * t));
      d.heading.push_back(std::remainder(0.002 * t, 2 * kPi));
      d.location.push_back(static_cast<std::int32_t>((t / 50) % 7) - 1);  // -1 .. 5
      d.target.push_back(static_cast<std::int32_t>(t / 300) % 2);
      d.episode.push_back(static_cast<std::int32_t>(e));
    }
  }
  return d;
}

std::vector<double> column(const std::vector<double>& v, std::size_t width, std::size_t c) {
  std::vector<double> out;
  for (std::size_t i = c; i < v.size(); i += width) out.push_back(v[i]);
  return out;
}

template <class F>
void expect_field(F&& f, const std::string& field) {
  try {
    f();
    ADD_FAILURE() << "no error, expected one for " << field;
  } catch (const Error& e) {
    EXPECT_EQ(e.field(), field) << e.what();
  }
}

// ---- noise -------------------------------------------------------------------------------------

TEST(SensorNoise, MomentsMatchSigmas) {
  Dataset d = make_dataset({20000});
  Dataset clean = d;
  add_sensor_noise(d, {});
  const double n = static_cast<double>(d.distance.size());
  double sd = 0, sd2 = 0, sc = 0, sc2 = 0;
  for (std::size_t i = 0; i < d.distance.size(); ++i) {
    double a = d.distance[i] - clean.distance[i], b = d.colour[i] - clean.colour[i];
    sd += a, sd2 += a * a, sc += b, sc2 += b * b;
  }
  // mean within 5 standard errors, variance within 3 %
  EXPECT_NEAR(sd / n, 0.0, 5 * 0.2 / std::sqrt(n));
  EXPECT_NEAR(sc / n, 0.0, 5 * 0.1 / std::sqrt(n));
  EXPECT_NEAR(sd2 / n, 0.04, 0.04 * 0.03);
  EXPECT_NEAR(sc2 / n, 0.01, 0.01 * 0.03);
  EXPECT_EQ(d.contact, clean.contact);  // contact_sigma defaults to 0
  EXPECT_EQ(d.x, clean.x);
  // the paper does not clip: noisy distances leave [0, 1]
  EXPECT_GT(*std::max_element(d.distance.begin(), d.distance.end()), 1.0);
  EXPECT_LT(*std::min_element(d.distance.begin(), d.distance.end()), 0.0);
}

TEST(SensorNoise, DrawsFromKeyedStreams) {
  Dataset d = make_dataset({300});
  Dataset clean = d;
  SensorNoiseOptions o;
  o.seed = 99;
  add_sensor_noise(d, o);
  for (std::size_t t : {0u, 1u, 150u, 299u}) {
    RngStream rd(make_key(99, kStreamDistanceNoise, 3, t));
    RngStream rc(make_key(99, kStreamColourNoise, 3, t));
    for (int j = 0; j < kSensors; ++j) {
      EXPECT_EQ(d.distance[t * kSensors + j], clean.distance[t * kSensors + j] + 0.2 * rd.normal());
      EXPECT_EQ(d.colour[t * kSensors + j], clean.colour[t * kSensors + j] + 0.1 * rc.normal());
    }
  }
}

TEST(SensorNoise, DeterministicAndIndependentOfWhatElseIsProcessed) {
  Dataset a = make_dataset({2000, 3000});
  Dataset b = a;
  Dataset prefix = slice_rows(a, 0, 1000);
  Dataset no_colour = a;
  add_sensor_noise(a, {});
  ExecutionContext ctx(2);
  add_sensor_noise(b, {}, &ctx);
  EXPECT_EQ(a.distance, b.distance);  // thread count
  EXPECT_EQ(a.colour, b.colour);
  add_sensor_noise(prefix, {});
  for (std::size_t i = 0; i < prefix.distance.size(); ++i) ASSERT_EQ(prefix.distance[i], a.distance[i]);
  // a slice from the middle of the run, told where it starts, gets the run's numbers
  Dataset middle = slice_rows(make_dataset({2000, 3000}), 2500, 2600);
  SensorNoiseOptions mo;
  mo.first_step = 2500;
  add_sensor_noise(middle, mo);
  for (std::size_t i = 0; i < middle.colour.size(); ++i)
    ASSERT_EQ(middle.colour[i], a.colour[2500 * kSensors + i]);
  SensorNoiseOptions o;
  o.colour_sigma = 0.0;
  add_sensor_noise(no_colour, o);
  EXPECT_EQ(no_colour.distance, a.distance);  // groups draw from their own streams
  // another robot, another dataset seed: other numbers
  Dataset r = make_dataset({2000, 3000});
  r.robot = 4;
  add_sensor_noise(r, {});
  EXPECT_NE(r.distance, a.distance);
  Dataset s = make_dataset({2000, 3000}, 6);
  add_sensor_noise(s, {});
  EXPECT_NE(s.distance, a.distance);
}

TEST(SensorNoise, ClipOption) {
  Dataset d = make_dataset({2000});
  SensorNoiseOptions o;
  o.clip = true;
  o.contact_sigma = 0.3;
  add_sensor_noise(d, o);
  for (const auto* g : {&d.distance, &d.colour, &d.contact})
    for (double v : *g) ASSERT_TRUE(v >= 0.0 && v <= 1.0) << v;
}

TEST(SensorNoise, Validation) {
  Dataset d = make_dataset({10});
  SensorNoiseOptions o;
  o.distance_sigma = -1;
  expect_field([&] { add_sensor_noise(d, o); }, "distance_sigma");
  expect_field([&] { sensor_noise_options_from_json(Json{{"colour_sigma", -0.1}}, "noise"); }, "noise.colour_sigma");
  expect_field([&] { sensor_noise_options_from_json(Json{{"sigma", 0.1}}, "noise"); }, "noise.sigma");
  SensorNoiseOptions j = sensor_noise_options_from_json(Json{{"distance_sigma", 0.3}, {"seed", 7}}, "noise");
  EXPECT_EQ(j.distance_sigma, 0.3);
  EXPECT_EQ(j.colour_sigma, 0.1);
  EXPECT_EQ(j.seed.value(), 7u);
  Dataset bad = make_dataset({10});
  bad.colour.pop_back();
  expect_field([&] { add_sensor_noise(bad, {}); }, "dataset.colour");
}

// ---- resampling --------------------------------------------------------------------------------

TEST(ResampleDataset, WholeStreamMatchesPerColumnResample) {
  Dataset d = make_dataset({1300, 1250, 1400});
  DatasetResampleOptions o;
  o.q = 100;
  Dataset r = resample_dataset(d, o);
  ASSERT_EQ(r.steps(), 40u);  // ceil(3950 / 100)
  EXPECT_EQ(r.sample_period, 100.0);
  EXPECT_EQ(r.environment, "test");
  EXPECT_EQ(r.robot, 3);
  for (int j : {0, 8, 16}) {
    auto ref = resample(column(d.distance, kSensors, j), 1, 100);
    auto got = column(r.distance, kSensors, j);
    for (std::size_t i = 0; i < ref.size(); ++i) EXPECT_NEAR(got[i], ref[i], 1e-13);
    ref = resample(column(d.contact, kSensors, j), 1, 100);
    got = column(r.contact, kSensors, j);
    for (std::size_t i = 0; i < ref.size(); ++i) EXPECT_NEAR(got[i], ref[i], 1e-13);
  }
  auto rx = resample(d.x, 1, 100), ra = resample(d.actuator, 1, 100);
  for (std::size_t i = 0; i < rx.size(); ++i) {
    EXPECT_NEAR(r.x[i], rx[i], 1e-10);
    EXPECT_NEAR(r.actuator[i], ra[i], 1e-12);
  }
  // integer channels: the value at input 100 j
  for (std::size_t jj = 0; jj < r.steps(); ++jj) {
    EXPECT_EQ(r.episode[jj], d.episode[100 * jj]);
    EXPECT_EQ(r.location[jj], d.location[100 * jj]);
    EXPECT_EQ(r.target[jj], d.target[100 * jj]);
  }
  ExecutionContext ctx(2);
  Dataset r2 = resample_dataset(d, o, &ctx);
  EXPECT_EQ(r2.distance, r.distance);
  EXPECT_EQ(r2.heading, r.heading);
}

TEST(ResampleDataset, PerEpisodeShowsEdgeEffect) {
  Dataset d = make_dataset({1300, 1300});
  std::fill(d.distance.begin(), d.distance.end(), 1.0);
  DatasetResampleOptions o;
  o.q = 100;
  o.per_episode = true;
  Dataset r = resample_dataset(d, o);
  ASSERT_EQ(r.steps(), 26u);
  for (std::size_t e = 0; e < 2; ++e) {
    EXPECT_NEAR(r.distance[(13 * e + 0) * kSensors], 0.505, 5e-4);
    EXPECT_NEAR(r.distance[(13 * e + 1) * kSensors], 1.088, 5e-4);
    EXPECT_NEAR(r.distance[(13 * e + 2) * kSensors], 0.956, 5e-4);
    EXPECT_EQ(r.episode[13 * e], static_cast<int>(e));
    EXPECT_EQ(r.location[13 * e + 5], d.location[1300 * e + 500]);
  }
  // the whole stream has no edge at the episode boundary: rows 12..14 are near 1
  o.per_episode = false;
  Dataset w = resample_dataset(d, o);
  ASSERT_EQ(w.steps(), 26u);
  for (std::size_t i = 11; i < 15; ++i) EXPECT_NEAR(w.distance[i * kSensors], 1.0, 1e-9) << i;
}

TEST(ResampleDataset, HeadingIsUnwrappedBeforeFiltering) {
  // steady turn: heading goes around the circle several times
  Dataset d = make_dataset({6000});
  for (std::size_t t = 0; t < d.steps(); ++t) d.heading[t] = std::remainder(0.004 * t, 2 * kPi);
  DatasetResampleOptions o;
  o.q = 30;
  Dataset r = resample_dataset(d, o);
  // a linear ramp passes the filter unchanged away from the ends (symmetric taps, unit gain)
  for (std::size_t j = 11; j + 11 < r.steps(); ++j) {
    double want = std::remainder(0.004 * 30 * j, 2 * kPi);
    double diff = std::remainder(r.heading[j] - want, 2 * kPi);
    EXPECT_NEAR(diff, 0.0, 1e-9) << j;
    EXPECT_TRUE(r.heading[j] > -kPi && r.heading[j] <= kPi);
  }
  o.unwrap_heading = false;
  Dataset raw = resample_dataset(d, o);
  double worst = 0.0;
  for (std::size_t j = 11; j + 11 < raw.steps(); ++j)
    worst = std::max(worst, std::abs(std::remainder(raw.heading[j] - r.heading[j], 2 * kPi)));
  EXPECT_GT(worst, 0.5);  // filtering across the ±pi jump is wrong
}

TEST(ResampleDataset, EmptyAndTinyDatasets) {
  Dataset empty;
  DatasetResampleOptions o;
  o.q = 30;
  EXPECT_EQ(resample_dataset(empty, o).steps(), 0u);
  o.per_episode = true;
  EXPECT_EQ(resample_dataset(empty, o).steps(), 0u);
  EXPECT_EQ(decimate(empty, {.factor = 4}).steps(), 0u);
  Dataset one = make_dataset({1});
  Dataset r = resample_dataset(one, o);
  ASSERT_EQ(r.steps(), 1u);
  // a single sample meets only the centre tap: sinc(0) * window(centre) / sum * p
  Resampler rs(1, 30);
  EXPECT_NEAR(r.x[0], one.x[0] * rs.taps()[rs.half_length()], 1e-12);
  EXPECT_EQ(r.episode[0], 0);
}

TEST(ResampleDataset, Validation) {
  Dataset d = make_dataset({100});
  DatasetResampleOptions o;
  o.q = 0;
  expect_field([&] { resample_dataset(d, o); }, "q");
  expect_field([&] { resample_options_from_json(Json{{"q", 30}, {"qq", 1}}, "resample"); }, "resample.qq");
  expect_field([&] { resample_options_from_json(Json{{"p", 0}}, "resample"); }, "resample.p");
  auto j = resample_options_from_json(Json{{"q", 50}, {"per_episode", true}}, "resample");
  EXPECT_EQ(j.q, 50);
  EXPECT_TRUE(j.per_episode);
}

// The causal filter: output j is the plain mean of the q inputs ending at q*j, and no output
// changes when later inputs do (the control for the non-causal Matlab filter's look-ahead).
TEST(ResampleDataset, CausalFilterIsTheMeanOfThePastPeriod) {
  Dataset d = make_dataset({1000, 437});
  DatasetResampleOptions o;
  o.q = 30;
  o.causal = true;
  const Dataset r = resample_dataset(d, o);
  ASSERT_EQ(r.steps(), (d.steps() + 29) / 30);
  EXPECT_EQ(r.sample_period, 30.0);
  for (std::size_t j = 0; j < r.steps(); ++j) {
    const std::size_t end = 30 * j + 1, begin = end >= 30 ? end - 30 : 0;
    double x = 0, a = 0, dist = 0;
    for (std::size_t t = begin; t < end; ++t) {
      x += d.x[t] / (end - begin);
      a += d.actuator[t] / (end - begin);
      dist += d.distance[t * kSensors + 4] / (end - begin);
    }
    EXPECT_NEAR(r.x[j], x, 1e-9) << j;
    EXPECT_NEAR(r.actuator[j], a, 1e-12) << j;
    EXPECT_NEAR(r.distance[j * kSensors + 4], dist, 1e-12) << j;
    EXPECT_EQ(r.episode[j], d.episode[30 * j]);
  }
  // the future does not reach back: change every input after row 600; outputs 0..20 stay
  Dataset later = d;
  for (std::size_t t = 601; t < later.steps(); ++t) later.actuator[t] += 100.0, later.x[t] -= 50.0;
  const Dataset rl = resample_dataset(later, o);
  for (std::size_t j = 0; j <= 20; ++j) EXPECT_EQ(rl.actuator[j], r.actuator[j]) << j;
  // ... while Matlab's filter, centred on 30 j, does reach back ~10 samples
  o.causal = false;
  const Dataset m = resample_dataset(d, o), ml = resample_dataset(later, o);
  EXPECT_NE(ml.actuator[15], m.actuator[15]);
  // JSON: "filter": "causal" | "matlab"; the causal filter only downsamples
  EXPECT_TRUE(resample_options_from_json(Json{{"q", 100}, {"filter", "causal"}}, "resample").causal);
  EXPECT_FALSE(resample_options_from_json(Json{{"q", 100}, {"filter", "matlab"}}, "resample").causal);
  expect_field([&] { resample_options_from_json(Json{{"q", 100}, {"filter", "boxcar"}}, "resample"); },
               "resample.filter");
  expect_field([&] { resample_options_from_json(Json{{"p", 2}, {"q", 3}, {"filter", "causal"}}, "resample"); },
               "resample.p");
}

// ---- decimation --------------------------------------------------------------------------------

TEST(Decimate, KeepsEveryNthRow) {
  Dataset d = make_dataset({500, 203});
  Dataset r = decimate(d, {.factor = 30, .phase = 7});
  std::vector<std::size_t> idx;
  for (std::size_t t = 7; t < d.steps(); t += 30) idx.push_back(t);
  ASSERT_EQ(r.steps(), idx.size());
  EXPECT_EQ(r.sample_period, 30.0);
  for (std::size_t i = 0; i < idx.size(); ++i) {
    EXPECT_EQ(r.x[i], d.x[idx[i]]);
    EXPECT_EQ(r.heading[i], d.heading[idx[i]]);
    EXPECT_EQ(r.episode[i], d.episode[idx[i]]);
    for (int j = 0; j < kSensors; ++j) EXPECT_EQ(r.distance[i * kSensors + j], d.distance[idx[i] * kSensors + j]);
  }
  expect_field([&] { decimate(d, {.factor = 3, .phase = 3}); }, "phase");
  expect_field([&] { decimate(d, {.factor = 0}); }, "factor");
  EXPECT_EQ(decimate(d, {.factor = 1}).x, d.x);
}

// ---- normalisation -----------------------------------------------------------------------------

TEST(PoseTransform, BoxRoundTrip) {
  PoseTransform p = PoseTransform::from_box(-100, 1400, 20, 1520);
  EXPECT_DOUBLE_EQ(p.norm_x(-100), 0.0);
  EXPECT_DOUBLE_EQ(p.norm_x(1400), 1.0);
  EXPECT_DOUBLE_EQ(p.norm_y(770), 0.5);
  for (double x : {-100.0, 3.25, 777.0, 1400.0}) EXPECT_NEAR(p.world_x(p.norm_x(x)), x, 1e-12);
  for (double y : {20.0, 500.5, 1520.0}) EXPECT_NEAR(p.world_y(p.norm_y(y)), y, 1e-12);
  EXPECT_DOUBLE_EQ(PoseTransform::norm_heading(kPi), 1.0);
  EXPECT_DOUBLE_EQ(PoseTransform::norm_heading(0.0), 0.5);
  EXPECT_NEAR(PoseTransform::norm_heading(-kPi / 2), 0.25, 1e-16);
  for (double h : {-3.0, -1.0, 0.0, 0.5, 3.1, kPi}) {
    double n = PoseTransform::norm_heading(h);
    EXPECT_GT(n, 0.0);
    EXPECT_LE(n, 1.0);
    EXPECT_NEAR(PoseTransform::world_heading(n), h, 1e-12);
  }
  // a predicted value beyond [0, 1] maps back into (-pi, pi]
  EXPECT_NEAR(PoseTransform::world_heading(1.25), -kPi / 2, 1e-12);
  EXPECT_NEAR(heading_from_sincos(std::sin(2.5), std::cos(2.5)), 2.5, 1e-15);
  expect_field([] { PoseTransform::from_box(0, 0, 0, 1); }, "x_max");
  expect_field([] { PoseTransform::from_box(0, 1, 2, 1); }, "y_max");
  expect_field([] { pose_transform_from_json(Json{{"x_min", 0}, {"x_max", 1}, {"y_min", 0}}, "pose"); }, "pose.y_max");
  expect_field([] { pose_transform_from_json(Json{{"x_min", 0}, {"x_max", -1}, {"y_min", 0}, {"y_max", 1}}, "pose"); },
               "pose.x_max");
}

TEST(PoseTransform, FromDataAndWrap) {
  Dataset d = make_dataset({400});
  PoseTransform p = PoseTransform::from_data(d);
  EXPECT_EQ(p.x_min, *std::min_element(d.x.begin(), d.x.end()));
  EXPECT_EQ(p.y_max, *std::max_element(d.y.begin(), d.y.end()));
  ChannelMatrixOptions o;
  o.pose = p;
  ChannelMatrix m = channel_matrix(d, {"pose_norm"}, o);
  ASSERT_EQ(m.cols, 3u);
  EXPECT_EQ(m.column_names, (std::vector<std::string>{"x_norm", "y_norm", "heading_norm"}));
  double lo = 1, hi = 0;
  for (std::size_t t = 0; t < m.rows; ++t) {
    lo = std::min(lo, m.data[t * 3]);
    hi = std::max(hi, m.data[t * 3]);
    EXPECT_NEAR(p.world_x(m.data[t * 3]), d.x[t], 1e-9);
    EXPECT_NEAR(p.world_y(m.data[t * 3 + 1]), d.y[t], 1e-9);
    EXPECT_NEAR(PoseTransform::world_heading(m.data[t * 3 + 2]), d.heading[t], 1e-12);
  }
  EXPECT_EQ(lo, 0.0);
  EXPECT_EQ(hi, 1.0);
  EXPECT_DOUBLE_EQ(wrap_angle(3 * kPi), kPi);
  EXPECT_DOUBLE_EQ(wrap_angle(-kPi), kPi);
  EXPECT_NEAR(wrap_angle(-3 * kPi / 2), kPi / 2, 1e-15);
  Dataset flat = make_dataset({10});
  std::fill(flat.x.begin(), flat.x.end(), 3.0);
  expect_field([&] { PoseTransform::from_data(flat); }, "dataset.x");
}

// ---- splits ------------------------------------------------------------------------------------

TEST(Splits, TMazeThreeFoldsOfSixtyEpisodes) {
  std::vector<int> eps(60);
  for (int i = 0; i < 60; ++i) eps[i] = i;
  for (bool shuffle : {false, true}) {
    auto folds = kfold_by_episode(eps, 3, shuffle, 17);
    ASSERT_EQ(folds.size(), 3u);
    std::multiset<int> tested;
    for (const auto& f : folds) {
      EXPECT_EQ(f.train.size(), 40u);
      EXPECT_EQ(f.test.size(), 20u);
      std::set<int> all(f.train.begin(), f.train.end());
      for (int e : f.test) {
        EXPECT_FALSE(all.count(e)) << "episode in both train and test";
        all.insert(e);
        tested.insert(e);
      }
      EXPECT_EQ(all.size(), 60u);
    }
    EXPECT_EQ(tested.size(), 60u);
    for (int e : eps) EXPECT_EQ(tested.count(e), 1u) << e;
  }
  auto plain = kfold_by_episode(eps, 3);
  EXPECT_EQ(plain[1].test.front(), 20);
  EXPECT_EQ(plain[1].test.back(), 39);
  EXPECT_EQ(kfold_by_episode(eps, 3, true, 17)[0].test, kfold_by_episode(eps, 3, true, 17)[0].test);
  EXPECT_NE(kfold_by_episode(eps, 3, true, 17)[0].test, kfold_by_episode(eps, 3, true, 18)[0].test);
  auto uneven = kfold_by_episode({0, 1, 2, 3, 4, 5, 6}, 3);
  EXPECT_EQ(uneven[0].test.size() + uneven[1].test.size() + uneven[2].test.size(), 7u);
  expect_field([&] { kfold_by_episode(eps, 1); }, "folds");
  expect_field([&] { kfold_by_episode({1, 2}, 3); }, "folds");
  expect_field([&] { kfold_by_episode({1, 2, 2}, 2); }, "episodes");
}

TEST(Splits, EpisodesAndRows) {
  Dataset d = make_dataset({10, 20, 5, 7});
  EXPECT_EQ(episode_ids(d), (std::vector<int>{0, 1, 2, 3}));
  auto ranges = episode_ranges(d);
  ASSERT_EQ(ranges.size(), 4u);
  EXPECT_EQ(ranges[1].begin, 10u);
  EXPECT_EQ(ranges[1].end, 30u);
  EXPECT_EQ(ranges[3].episode, 3);
  Dataset s = select_episodes(d, {2, 0});
  ASSERT_EQ(s.steps(), 15u);
  for (std::size_t i = 0; i < 5; ++i) EXPECT_EQ(s.x[i], d.x[30 + i]);
  for (std::size_t i = 0; i < 10; ++i) EXPECT_EQ(s.x[5 + i], d.x[i]);
  EXPECT_EQ(s.distance[5 * kSensors + 3], d.distance[3]);
  expect_field([&] { select_episodes(d, {0, 9}); }, "episodes[1]");
  Dataset sl = slice_rows(d, 12, 14);
  EXPECT_EQ(sl.steps(), 2u);
  EXPECT_EQ(sl.colour[kSensors], d.colour[13 * kSensors]);
  expect_field([&] { slice_rows(d, 0, 100); }, "end");

  Dataset e4 = make_dataset({4000});
  StepSplit st = split_steps(e4, 2400, 1200);
  EXPECT_EQ(st.train.begin, 0u);
  EXPECT_EQ(st.train.end, 2400u);
  EXPECT_EQ(st.test.begin, 2400u);
  EXPECT_EQ(st.test.end, 3600u);
  expect_field([&] { split_steps(e4, 2400, 1700); }, "test_steps");
}

// ---- faulty sensors ----------------------------------------------------------------------------

TEST(BrokenSensors, ChooseAndMask) {
  std::vector<int> counts(kSensors, 0);
  for (std::uint64_t run = 0; run < 400; ++run) {
    auto s = choose_broken_sensors(5, 42, run);
    ASSERT_EQ(s.size(), 5u);
    EXPECT_TRUE(std::is_sorted(s.begin(), s.end()));
    EXPECT_EQ(std::set<int>(s.begin(), s.end()).size(), 5u);
    for (int j : s) counts[j]++;
  }
  // uniform: each sensor expected 400 * 5 / 17 ≈ 117.6 times
  for (int c : counts) EXPECT_NEAR(c, 117.6, 45);
  EXPECT_EQ(choose_broken_sensors(3, 1, 2), choose_broken_sensors(3, 1, 2));
  EXPECT_EQ(choose_broken_sensors(17, 1, 2).size(), 17u);
  EXPECT_TRUE(choose_broken_sensors(0, 1, 2).empty());
  expect_field([] { choose_broken_sensors(18, 1, 2); }, "broken_sensors");

  Dataset d = make_dataset({100});
  Dataset m = d;
  mask_sensors(m, {2, 9}, 40, 60);
  for (std::size_t t = 0; t < 100; ++t)
    for (int j = 0; j < kSensors; ++j) {
      bool masked = t >= 40 && t < 60 && (j == 2 || j == 9);
      EXPECT_EQ(m.distance[t * kSensors + j], masked ? 0.0 : d.distance[t * kSensors + j]);
    }
  EXPECT_EQ(m.colour, d.colour);
  expect_field([&] { mask_sensors(m, {17}); }, "sensors[0]");
}

// ---- matrices ----------------------------------------------------------------------------------

TEST(ChannelMatrix, SelectsColumnsInOrder) {
  Dataset d = make_dataset({30, 20});
  ChannelMatrix m = channel_matrix(d, {"distance", "colour", "actuator", "colour_4", "heading_sin", "heading_cos",
                                       "x", "episode"},
                                   {}, 10, 40);
  ASSERT_EQ(m.rows, 30u);
  ASSERT_EQ(m.cols, 17u + 17u + 1u + 1u + 2u + 1u + 1u);
  EXPECT_EQ(m.column_names[0], "distance_0");
  EXPECT_EQ(m.column_names[17], "colour_0");
  EXPECT_EQ(m.column_names[34], "actuator");
  EXPECT_EQ(m.column_names[35], "colour_4");
  for (std::size_t r = 0; r < m.rows; ++r) {
    std::size_t t = r + 10;
    const double* row = &m.data[r * m.cols];
    for (int j = 0; j < kSensors; ++j) {
      EXPECT_EQ(row[j], d.distance[t * kSensors + j]);
      EXPECT_EQ(row[17 + j], d.colour[t * kSensors + j]);
    }
    EXPECT_EQ(row[34], d.actuator[t]);
    EXPECT_EQ(row[35], d.colour[t * kSensors + 4]);
    EXPECT_EQ(row[36], std::sin(d.heading[t]));
    EXPECT_EQ(row[37], std::cos(d.heading[t]));
    EXPECT_EQ(row[38], d.x[t]);
    EXPECT_EQ(row[39], d.episode[t]);
  }
  auto e = m.eigen();
  EXPECT_EQ(e.rows(), 30);
  EXPECT_EQ(e(3, 34), d.actuator[13]);
}

TEST(ChannelMatrix, OneHot) {
  Dataset d = make_dataset({400});  // location -1..5, target 0..1
  ChannelMatrix m = channel_matrix(d, {"location_onehot"});
  ASSERT_EQ(m.cols, 6u);
  for (std::size_t t = 0; t < m.rows; ++t) {
    double sum = 0;
    for (std::size_t k = 0; k < 6; ++k) {
      EXPECT_EQ(m.data[t * 6 + k], d.location[t] == static_cast<int>(k) ? 1.0 : 0.0);
      sum += m.data[t * 6 + k];
    }
    EXPECT_EQ(sum, d.location[t] < 0 ? 0.0 : 1.0);
  }
  ChannelMatrixOptions o;
  o.num_locations = 30;
  o.num_targets = 4;
  ChannelMatrix w = channel_matrix(d, {"target_onehot", "location_onehot"}, o, 0, 10);
  EXPECT_EQ(w.cols, 34u);
  EXPECT_EQ(w.column_names[4], "location_onehot_0");
  o.num_locations = 3;
  expect_field([&] { channel_matrix(d, {"location_onehot"}, o); }, "num_locations");
}

TEST(ChannelMatrix, Errors) {
  Dataset d = make_dataset({10});
  expect_field([&] { channel_matrix(d, {"distance", "colours"}); }, "channels[1]");
  expect_field([&] { channel_matrix(d, {"distance_17"}); }, "channels[0]");
  expect_field([&] { channel_matrix(d, {"distance_x"}); }, "channels[0]");
  expect_field([&] { channel_matrix(d, {"actuator", "x_norm"}); }, "channels[1]");
  expect_field([&] { channel_matrix(d, {"x"}, {}, 5, 11); }, "end");
  EXPECT_EQ(channel_matrix(d, {"heading_norm"}).cols, 1u);
}

}  // namespace
}  // namespace rcnav::data
