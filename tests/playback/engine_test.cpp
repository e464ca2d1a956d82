#include "playback/engine.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

namespace mocap {
namespace {

// A ring of coupled oscillators: each one's Control() reads its neighbours'
// positions (shared state of the last step) into a force; Animate() integrates
// only its own state. The lectures' rule makes the order irrelevant.
struct Oscillator : SimObject {
  std::vector<Oscillator*>* all = nullptr;
  int index = 0;
  double x = 0, v = 0, force = 0;
  void Control(double, double) override {
    const int n = static_cast<int>(all->size());
    const Oscillator* left = (*all)[(index + n - 1) % n];
    const Oscillator* right = (*all)[(index + 1) % n];
    force = -2.0 * x + 0.7 * (left->x + right->x - 2 * x);
  }
  void Animate(double, double dt) override {
    v += force * dt;
    x += v * dt;
  }
};

TEST(Engine, RefusesInvalidOptions) {
  Engine e;
  EngineOptions o;
  o.dt = 0;
  EXPECT_FALSE(e.Create(o).ok());
  o.dt = NAN;
  EXPECT_FALSE(e.Create(o).ok());
  o.dt = 2;
  EXPECT_FALSE(e.Create(o).ok());
}

TEST(Engine, CutsFramesIntoStepsOfAtMostDt) {
  Engine e;
  ASSERT_TRUE(e.Create({0.01}).ok());
  e.Advance(1.0 / 30.0);  // 3.33 -> 4 steps
  EXPECT_EQ(e.steps(), 4);
  e.Advance(0.02);
  EXPECT_EQ(e.steps(), 6);
  EXPECT_NEAR(e.time(), 1.0 / 30.0 + 0.02, 1e-15);
}

TEST(Engine, ResultDoesNotDependOnObjectOrder) {
  const auto run = [](const std::vector<int>& order) {
    std::vector<Oscillator> objects(7);
    std::vector<Oscillator*> ring;
    for (int i = 0; i < 7; ++i) {
      objects[i].all = &ring;
      objects[i].index = i;
      objects[i].x = 0.1 * i - 0.3 * (i % 2);
      ring.push_back(&objects[i]);
    }
    Engine e;
    EXPECT_TRUE(e.Create({1.0 / 200}).ok());
    for (int i : order) e.Add(&objects[i]);
    for (int f = 0; f < 60; ++f) e.Advance(1.0 / 30);
    std::vector<double> x;
    for (const auto& o : objects) x.push_back(o.x);
    return x;
  };
  std::vector<int> order = {0, 1, 2, 3, 4, 5, 6};
  const auto reference = run(order);
  std::mt19937 rng(3);
  for (int k = 0; k < 5; ++k) {
    std::shuffle(order.begin(), order.end(), rng);
    EXPECT_EQ(run(order), reference);  // bit-identical
  }
  // Object 3 starts at rest at x = 0: only the coupling moves it, so the
  // neighbours' state really flows through Control().
  EXPECT_GT(std::abs(reference[3]), 1e-3);
}

}  // namespace
}  // namespace mocap
