// Scenario files: every file in sim/scenarios loads with every variant, and
// an unknown or invalid field is an error naming the file, the field and
// why. Worlds are deterministic in their seed.
#include "cobsp_sim/scenario.hpp"

#include <gtest/gtest.h>

#include <filesystem>

namespace cobsp::sim {
namespace {

const std::string kDir = COBSP_SCENARIO_DIR;

nlohmann::json minimal() {
  return nlohmann::json::parse(R"({
    "name": "t", "duration_s": 10,
    "world": {"area_m": [0, -100, 500, 100]},
    "robots": [{"id": 1, "start_m": [0, 0]}]
  })");
}

TEST(Scenario, EveryFileAndVariantLoads) {
  int files = 0;
  for (const auto& entry : std::filesystem::directory_iterator(kDir)) {
    if (entry.path().extension() != ".json") continue;
    ++files;
    auto s = load_scenario(entry.path().string());
    ASSERT_TRUE(s) << s.status().to_string();
    for (const std::string& v : s->variants) {
      auto sv = with_variant(*s, v);
      ASSERT_TRUE(sv) << sv.status().to_string();
      EXPECT_EQ(sv->variant, v);
      EXPECT_TRUE(generate_world(sv->world, sv->seed)) << entry.path() << " / " << v;
    }
  }
  EXPECT_GE(files, 6) << "E1-E5 and the consistency flight";
}

TEST(Scenario, UnknownFieldNamesFileAndField) {
  nlohmann::json j = minimal();
  j["robots"][0]["sped_m_s"] = 12;
  auto s = parse_scenario(j, "my.json");
  ASSERT_FALSE(s);
  EXPECT_EQ(s.status().message(), "my.json: field 'robots[0].sped_m_s' is unknown");
}

TEST(Scenario, InvalidValuesSayWhy) {
  const auto error = [](nlohmann::json j) {
    auto s = parse_scenario(j, "f.json");
    return s ? std::string("accepted") : s.status().message();
  };
  nlohmann::json j = minimal();
  j["world"]["area_m"] = {0, 0, -1, 5};
  EXPECT_EQ(error(j),
            "f.json: field 'world.area_m' must be [x_min, y_min, x_max, y_max] with max > min");
  j = minimal();
  j["robots"][0]["speed_m_s"] = "fast";
  EXPECT_EQ(error(j), "f.json: field 'robots[0].speed_m_s' must be a number");
  j = minimal();
  j["world"]["regions"] = {{{"name", "k"}, {"kind", "known"}, {"area_m", {0, 0, 10, 10}}}};
  EXPECT_EQ(error(j), "f.json: field 'world.regions[0].prior_sigma_m' is required");
  j = minimal();
  j["robots"][0]["goal"] = "nowhere";
  EXPECT_EQ(
      error(j),
      "f.json: field 'robots[0].goal' must name a goal region of world.regions (is 'nowhere')");
  j = minimal();
  j["camera"] = {{"keyframe_rate_hz", 3}};
  EXPECT_EQ(error(j), "f.json: field 'camera.keyframe_rate_hz' must divide imu.rate_hz");
  j = minimal();
  j["robots"].push_back({{"id", 1}, {"start_m", {0, 10}}});
  EXPECT_EQ(error(j), "f.json: field 'robots[1].id' is used twice");
  EXPECT_FALSE(load_scenario("/nonexistent.json"));
  j = minimal();
  j["planning"] = {{"units", "furlongs"}};
  EXPECT_EQ(error(j), "f.json: field 'planning.units' must be unitless or thesis (is 'furlongs')");
  j["planning"] = {{"beta_x_m", -1}};
  EXPECT_EQ(error(j), "f.json: field 'planning.beta_x_m' must be > 0");
  j["planning"] = {{"position_scale_m2", 0}};
  EXPECT_NE(error(j).find("f.json: field 'planning' ObjectiveOptions"), std::string::npos)
      << error(j);
  j["planning"] = {{"replan_period_s", 0}};
  EXPECT_EQ(error(j), "f.json: field 'planning.replan_period_s' must be > 0");
}

// The planning section sets the objective's bounds, units and weights'
// source, and the closed loop's periods, over the library's defaults.
TEST(Scenario, PlanningSectionOverridesTheDefaults) {
  auto plain = parse_scenario(minimal(), "t");
  ASSERT_TRUE(plain);
  EXPECT_EQ(plain->planning.objective.distance_scale, planning::ObjectiveOptions{}.distance_scale);
  EXPECT_FALSE(plain->planning.replan_period);
  nlohmann::json j = minimal();
  j["planning"] = {{"units", "thesis"},     {"alpha_from", "candidate"},
                   {"beta_x_m", 100},       {"beta_c_mg", 1},
                   {"replan_period_s", 10}, {"expendable_stop_sigma_m", 5}};
  j["planning"]["bsp_mr_fixed_weights"] = {{"path", 2}, {"position", 0.5}};
  j["planning"]["duration_s"] = 99;
  auto s = parse_scenario(j, "t");
  ASSERT_TRUE(s) << s.status().to_string();
  const planning::ObjectiveOptions& o = s->planning.objective;
  EXPECT_EQ(o.alpha_from, planning::AlphaFrom::kCandidate);
  EXPECT_DOUBLE_EQ(o.beta_x, 100.0 * 100.0);
  EXPECT_DOUBLE_EQ(o.beta_c, kMilliG * kMilliG);
  EXPECT_DOUBLE_EQ(o.distance_scale, 1.0);
  EXPECT_DOUBLE_EQ(o.position_scale, 1.0);
  EXPECT_DOUBLE_EQ(o.calibration_scale, kMilliG * kMilliG);
  EXPECT_TRUE(o.bsp_mr_fixed_weights);
  EXPECT_EQ(o.bsp_mr_path_weight, 2.0);
  EXPECT_EQ(o.bsp_mr_position_weight, 0.5);
  EXPECT_FALSE(plain->planning.objective.bsp_mr_fixed_weights);
  EXPECT_EQ(s->planning.replan_period, 10.0);
  EXPECT_EQ(s->planning.duration, 99.0);
  EXPECT_FALSE(plain->planning.duration);
  EXPECT_EQ(s->planning.expendable_stop_sigma, 5.0);
}

TEST(Scenario, WorldIsDeterministicInItsSeed) {
  auto s = parse_scenario(minimal(), "t");
  ASSERT_TRUE(s);
  auto a = generate_world(s->world, 5), b = generate_world(s->world, 5),
       c = generate_world(s->world, 6);
  ASSERT_TRUE(a && b && c);
  ASSERT_EQ(a->landmarks.size(), b->landmarks.size());
  EXPECT_EQ(a->landmarks.size(), 234u) << "density x area";
  for (std::size_t i = 0; i < a->landmarks.size(); ++i) {
    ASSERT_EQ(a->landmarks[i].p_W, b->landmarks[i].p_W);
  }
  EXPECT_NE(a->landmarks[0].p_W, c->landmarks[0].p_W);
}

TEST(Scenario, DarkRegionsHaveNoLandmarks) {
  nlohmann::json j = minimal();
  j["world"]["regions"] = {{{"name", "d"}, {"kind", "dark"}, {"area_m", {100, -100, 300, 100}}}};
  auto s = parse_scenario(j, "t");
  ASSERT_TRUE(s) << s.status().to_string();
  auto w = generate_world(s->world, 1);
  ASSERT_TRUE(w);
  EXPECT_GT(w->landmarks.size(), 100u);
  for (const Landmark& l : w->landmarks)
    EXPECT_FALSE(s->world.regions[0].area.contains(l.p_W.x(), l.p_W.y()));
}

}  // namespace
}  // namespace cobsp::sim
