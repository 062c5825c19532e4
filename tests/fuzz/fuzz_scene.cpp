// Scene JSON, as PUT /v1/scene and scene files give it (relative paths
// resolve against models/, so the seeds' robots and meshes load).
#include <string>

#include "core/json_reader.h"
#include "fuzz_target.h"
#include "kvp/scene.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(kvp::fuzz::asText(data, size));
  return kvp::fuzz::expectErrorsOnly([&] {
    kvp::parseJson(text, "scene.json");  // the JSON layer alone first: depth, numbers, syntax
    kvp::Scene::fromJson(text, "scene.json", KVP_SOURCE_DIR "/models/bartender");
  });
}
