#include "vision/config.h"

#include <yaml-cpp/yaml.h>
#include <cmath>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/json_reader.h"

namespace kvp::vision {

using nlohmann::json;

namespace {

// A YAML document as the JSON it means: mappings, sequences, and scalars as
// integers, numbers, booleans or strings (in that order of trying).
json yamlToJson(const YAML::Node& node, const std::string& file, int depth) {
  if (depth > kMaxJsonDepth)
    throw ParseError("mappings and sequences nested more than " + std::to_string(kMaxJsonDepth) + " levels deep",
                     Location{file, node.Mark().line + 1, node.Mark().column + 1, {}});
  switch (node.Type()) {
    case YAML::NodeType::Map: {
      json out = json::object();
      for (const auto& entry : node) {
        const YAML::Node key = entry.first, value = entry.second;
        out[key.as<std::string>()] = yamlToJson(value, file, depth + 1);
      }
      return out;
    }
    case YAML::NodeType::Sequence: {
      json out = json::array();
      for (const auto& item : node) out.push_back(yamlToJson(item, file, depth + 1));
      return out;
    }
    case YAML::NodeType::Scalar: {
      long long i = 0;
      double d = 0;
      bool b = false;
      if (YAML::convert<long long>::decode(node, i)) return i;
      if (YAML::convert<double>::decode(node, d)) return d;
      if (YAML::convert<bool>::decode(node, b)) return b;
      return node.Scalar();
    }
    default: return nullptr;
  }
}

bool isYaml(const std::string& path) {
  for (const char* ending : {".yaml", ".yml"}) {
    const std::string end(ending);
    if (path.size() >= end.size() && path.compare(path.size() - end.size(), end.size(), end) == 0) return true;
  }
  return false;
}

}  // namespace

VisionConfig VisionConfig::fromFile(const std::string& path) {
  const std::string text = readInputFile(path, "vision configuration");
  if (!isYaml(path)) return fromJson(text, path);
  json root;
  try {
    root = yamlToJson(YAML::Load(text), path, 0);
  } catch (const YAML::Exception& e) {
    throw ParseError("not valid YAML: " + e.msg, Location{path, e.mark.line + 1, e.mark.column + 1, {}});
  }
  return fromDocument(root, path);
}

VisionConfig VisionConfig::fromJson(const std::string& text, const std::string& file) {
  return fromDocument(parseJson(text, file), file);
}

VisionConfig VisionConfig::fromDocument(const nlohmann::json& root, const std::string& file) {
  const JsonReader r(file, "(document)");
  r.object(root, "");
  r.checkFields(root, "",
                {"$schema", "liquid_hsv_min", "liquid_hsv_max", "full_fraction", "surface_z", "surface_tolerance",
                 "min_above", "min_height", "max_height", "min_radius", "max_radius", "max_neck_ratio", "neck_band",
                 "min_pixels", "cell", "match_tolerance", "object_type", "empty_fluent"});
  VisionConfig c;
  auto hsv = [&](const char* key, std::array<int, 3>& out) {
    const json* j = JsonReader::optional(root, key);
    if (!j) return;
    if (!j->is_array() || j->size() != 3) r.fail(key, "expected [H, S, V], got " + describeJson(*j));
    out[0] = static_cast<int>(r.integer((*j)[0], jsonPath(key, 0), 0, 180));
    out[1] = static_cast<int>(r.integer((*j)[1], jsonPath(key, 1), 0, 255));
    out[2] = static_cast<int>(r.integer((*j)[2], jsonPath(key, 2), 0, 255));
  };
  hsv("liquid_hsv_min", c.liquid_hsv_min);
  hsv("liquid_hsv_max", c.liquid_hsv_max);
  for (int i = 0; i < 3; ++i)
    if (c.liquid_hsv_min[static_cast<std::size_t>(i)] > c.liquid_hsv_max[static_cast<std::size_t>(i)])
      r.fail(jsonPath("liquid_hsv_min", static_cast<std::size_t>(i)),
             "is above liquid_hsv_max[" + std::to_string(i) + "]: the range is empty");
  auto length = [&](const char* key, double& out, double max) {
    if (const json* j = JsonReader::optional(root, key)) {
      out = r.positive(*j, key);
      if (out > max) r.fail(key, showNumber(out) + " m is beyond " + showNumber(max) + " m");
    }
  };
  if (const json* j = JsonReader::optional(root, "full_fraction")) {
    c.full_fraction = r.number(*j, "full_fraction");
    if (!(c.full_fraction > 0 && c.full_fraction <= 1))
      r.fail("full_fraction", showNumber(c.full_fraction) + " is outside (0, 1]");
  }
  if (const json* j = JsonReader::optional(root, "surface_z")) {
    c.surface_z = r.number(*j, "surface_z");
    if (std::abs(*c.surface_z) > 1e4) r.fail("surface_z", showNumber(*c.surface_z) + " m is beyond 10 km");
  }
  length("surface_tolerance", c.surface_tolerance, 0.2);
  length("min_above", c.min_above, 0.5);
  length("min_height", c.min_height, 5.0);
  length("max_height", c.max_height, 5.0);
  length("min_radius", c.min_radius, 2.0);
  length("max_radius", c.max_radius, 2.0);
  length("neck_band", c.neck_band, 1.0);
  length("cell", c.cell, 0.5);
  if (c.cell < 0.001) r.fail("cell", "cells smaller than 1 mm make the top view too large");
  length("match_tolerance", c.match_tolerance, 10.0);
  if (const json* j = JsonReader::optional(root, "max_neck_ratio")) c.max_neck_ratio = r.positive(*j, "max_neck_ratio");
  if (const json* j = JsonReader::optional(root, "min_pixels"))
    c.min_pixels = static_cast<int>(r.integer(*j, "min_pixels", 1, 1000000));
  if (auto s = r.optionalString(root, "object_type", "")) c.object_type = *s;
  if (auto s = r.optionalString(root, "empty_fluent", "")) c.empty_fluent = *s;
  if (c.min_height >= c.max_height) r.fail("max_height", "is not above min_height " + showNumber(c.min_height));
  if (c.min_radius >= c.max_radius) r.fail("max_radius", "is not above min_radius " + showNumber(c.min_radius));
  return c;
}

}  // namespace kvp::vision
