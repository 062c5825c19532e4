#pragma once
// Larger bartender scenes, for benchmarks and tests: M arms (the bartender
// arm, models/bartender/arm.urdf) along a bar, bottles on it, a dishwasher
// rack at the right end that only the rightmost arm reaches.
//
// Layout (metres; the bar along x, the arms 1.1 apart at y = 0, facing +y):
// every arm has five places of its own (front left, right and far, back,
// back left), the
// outer arms two more at the bar's ends (the right one's second is the
// rack), and every two neighbours share a hand-off place midway. Bottles
// stand on the arms' own places, chosen with the seed; a bottle reaches the
// rack only through the hand-offs to its right. One camera above each arm
// sees that arm's places and the hand-offs beside it.

#include <cstdint>
#include <string>

namespace kvp {

struct BartenderSceneOptions {
  int bottles = 4;
  int arms = 2;
  std::uint64_t seed = 1;
  int known_full = 0;      // bottles whose content is known (full); the rest must be sensed
  std::string models_dir;  // folder holding arm.urdf and meshes/bottle.obj
};

// The scene as JSON text (api/schemas/scene.schema.json). Paths to the
// models are written relative to `output_dir`, the folder the scene will be
// read from, or absolute when `output_dir` is empty (standard output: the
// file may land anywhere). @throws kvp::ValidationError: fewer than 2 arms,
// more bottles than places (5·arms + 3), known_full outside [0, bottles],
// or no arm.urdf in models_dir.
std::string generateBartenderScene(const BartenderSceneOptions& options, const std::string& output_dir);

// The bartender models of this build (models/bartender of the source tree).
std::string defaultBartenderModels();

}  // namespace kvp
