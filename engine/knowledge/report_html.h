#pragma once
// A Solution (solve.h) as one self-contained HTML page (`kvp plan --format
// html`): a summary, the plan tree (collapsible; branches labelled with the
// sensed fact and each outcome; a subplan several branches share is drawn
// once, where it is first reached, and its other uses link to it), a
// search box that marks matching actions, the timing rows as a bar chart
// (inline SVG) and the extern calls with their cache hits. No script,
// style or font is loaded from anywhere: the page works offline.

#include <string>
#include <utility>
#include <vector>

#include "knowledge/solve.h"

namespace kvp::knowledge {

struct HtmlPage {
  std::string title = "KVP plan";
  // More summary lines (label, text), e.g. the scene and the motion time.
  std::vector<std::pair<std::string, std::string>> facts;
};

std::string toHtml(const Solution& solution, const HtmlPage& page = {});

}  // namespace kvp::knowledge
