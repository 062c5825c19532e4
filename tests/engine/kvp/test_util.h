#pragma once
// Shared by the kvp tests: where the bartender models live, and a check that
// a call throws a kvp::ValidationError at a given JSON path.

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "core/error.h"
#include "knowledge/plan.h"

namespace kvp::test {

inline std::string sourcePath(const std::string& rel) { return std::string(KVP_SOURCE_DIR) + "/" + rel; }
inline std::string bartenderDir() { return sourcePath("models/bartender"); }
inline std::string bartenderScene() { return bartenderDir() + "/scene.json"; }

inline std::string readFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

// A fresh, empty folder under the system temporary folder.
inline std::filesystem::path freshDir(const std::string& name) {
  auto p = std::filesystem::temp_directory_path() / ("kvp_kvp_test_" + name);
  std::filesystem::remove_all(p);
  std::filesystem::create_directories(p);
  return p;
}

// Runs f; expects a ValidationError whose JSON path is `path` and whose
// message contains `needle`. Returns the message (empty on failure).
inline std::string expectValidation(const std::function<void()>& f, const std::string& path,
                                    const std::string& needle) {
  try {
    f();
  } catch (const ValidationError& e) {
    EXPECT_EQ(e.where().path, path) << e.what();
    EXPECT_NE(e.message().find(needle), std::string::npos) << "message: " << e.message() << "\nexpected: " << needle;
    return e.message();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "expected a ValidationError at " << path << ", got: " << e.what();
    return "";
  }
  ADD_FAILURE() << "expected a ValidationError at " << path << ", nothing thrown";
  return "";
}

// Every root-to-leaf path of a plan: the branch outcomes taken and the actions.
struct Path {
  std::map<std::string, std::string> outcomes;
  std::vector<const knowledge::PlanNode*> actions;
};
inline void paths(const knowledge::Plan& plan, int node, Path current, std::vector<Path>& out) {
  while (plan.nodes[static_cast<std::size_t>(node)].kind == knowledge::PlanNode::Kind::kAction) {
    current.actions.push_back(&plan.nodes[static_cast<std::size_t>(node)]);
    node = plan.nodes[static_cast<std::size_t>(node)].next;
  }
  const auto& n = plan.nodes[static_cast<std::size_t>(node)];
  if (n.kind == knowledge::PlanNode::Kind::kDone) {
    out.push_back(current);
    return;
  }
  for (const auto& [label, child] : n.on) {
    Path p = current;
    p.outcomes[n.branch] = label;
    paths(plan, child, p, out);
  }
}

}  // namespace kvp::test
