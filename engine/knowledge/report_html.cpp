#include "knowledge/report_html.h"

#include <algorithm>
#include <cstdio>
#include <functional>
#include <sstream>

namespace kvp::knowledge {
namespace {

std::string escape(const std::string& s) {
  std::string out;
  out.reserve(s.size());
  for (char c : s) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      case '\'': out += "&#39;"; break;
      default: out += c;
    }
  }
  return out;
}

std::string fixed(double v, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

constexpr const char* kStyle = R"(
body{font:14px/1.45 system-ui,sans-serif;margin:1.5em auto;max-width:70em;padding:0 1em;color:#222}
h1{font-size:1.4em}h2{font-size:1.1em;margin-top:1.6em;border-bottom:1px solid #ddd}
table.facts td{padding:.1em .8em .1em 0;vertical-align:top}table.facts td:first-child{color:#666}
ol.seq{margin:.2em 0 .2em 1.2em;padding-left:1em}ol.seq>li{margin:.1em 0}
.action{font-family:ui-monospace,monospace}.done{color:#2a7a2a}.shared{color:#7a4a00}
details{margin:.2em 0 .2em .4em}summary{cursor:pointer}.branch>summary{font-weight:600}
.outcome>summary{font-family:ui-monospace,monospace}.hit{background:#ffe97a}
#find{width:22em;padding:.2em}.count{color:#666}
table.externs td,table.externs th{padding:.1em .8em;text-align:right}table.externs td:first-child{text-align:left}
)";

constexpr const char* kScript = R"(
const box=document.getElementById('find');
box.addEventListener('input',()=>{const q=box.value.trim().toLowerCase();let n=0;
for(const a of document.querySelectorAll('.action')){const hit=q!==''&&a.textContent.toLowerCase().includes(q);
a.classList.toggle('hit',hit);if(hit){n++;for(let d=a.closest('details');d;d=d.parentElement.closest('details'))d.open=true;}}
document.getElementById('hits').textContent=q===''?'':n+' found';});
)";

class TreeWriter {
 public:
  explicit TreeWriter(const Plan& plan) : plan_(plan), uses_(plan.uses()), drawn_(plan.nodes.size(), 0) {}

  std::string write() {
    std::ostringstream o;
    if (plan_.root < 0) return "<p>No plan.</p>\n";
    sequence(o, plan_.root);
    return o.str();
  }

 private:
  const Plan& plan_;
  std::vector<int> uses_;  // edges into each node from the nodes reached
  std::vector<char> drawn_;

  bool valid(int n) const { return n >= 0 && n < static_cast<int>(plan_.nodes.size()); }

  // The actions from `n` on, one list item each, until a branch or a leaf;
  // a node reached before (a shared subplan) is a link to where it is drawn.
  void sequence(std::ostringstream& o, int n) {
    o << "<ol class=\"seq\">\n";
    while (valid(n)) {
      const auto i = static_cast<std::size_t>(n);
      const PlanNode& p = plan_.nodes[i];
      if (p.kind != PlanNode::Kind::kDone && drawn_[i]) {
        o << "<li class=\"shared\">the subplan at <a href=\"#n" << n << "\">node " << n << "</a> (shared, used "
          << uses_[i] << " times)</li>\n";
        break;
      }
      drawn_[i] = 1;
      const std::string anchor =
          uses_[i] > 1 && p.kind != PlanNode::Kind::kDone ? " id=\"n" + std::to_string(n) + "\"" : "";
      if (p.kind == PlanNode::Kind::kDone) {
        o << "<li class=\"done\">done</li>\n";
        break;
      }
      if (p.kind == PlanNode::Kind::kAction) {
        o << "<li" << anchor << "><span class=\"action\">" << escape(p.call()) << "</span></li>\n";
        n = p.next;
        continue;
      }
      o << "<li" << anchor << "><details open class=\"branch\"><summary>branch on " << escape(p.branch)
        << "</summary>\n";
      for (const auto& [label, child] : p.on) {
        o << "<details open class=\"outcome\"><summary>" << escape(p.branch) << " = " << escape(label)
          << "</summary>\n";
        sequence(o, child);
        o << "</details>\n";
      }
      o << "</details></li>\n";
      break;
    }
    o << "</ol>\n";
  }
};

// The timing rows as horizontal bars, nested rows ("a/b") indented under
// their parent, each scaled to the largest.
std::string timingChart(const TimingRegistry& timing) {
  const std::vector<TimingRegistry::Entry> rows = timing.entries();
  if (rows.empty()) return "<p>No timing.</p>\n";
  double most = 0;
  for (const auto& r : rows) most = std::max(most, r.millis());
  if (most <= 0) most = 1;
  const int row_h = 20, label_w = 340, bar_w = 420;
  std::ostringstream o;
  o << "<svg role=\"img\" aria-label=\"timing\" width=\"" << label_w + bar_w + 110 << "\" height=\""
    << row_h * static_cast<int>(rows.size()) + 6 << "\" font-family=\"system-ui,sans-serif\" font-size=\"12\">\n";
  int y = 2;
  for (const auto& r : rows) {
    const auto depth = std::count(r.name.begin(), r.name.end(), '/');
    const std::string label = r.name.substr(r.name.rfind('/') == std::string::npos ? 0 : r.name.rfind('/') + 1);
    const double w = std::max(1.0, bar_w * r.millis() / most);
    o << "<g class=\"bar\"><text x=\"" << 4 + 14 * depth << "\" y=\"" << y + 14 << "\">" << escape(label)
      << "</text><rect x=\"" << label_w << "\" y=\"" << y + 3 << "\" width=\"" << fixed(w, 1) << "\" height=\""
      << row_h - 6 << "\" fill=\"" << (depth == 0 ? "#3b6ea8" : "#8fb3d9") << "\"/><text x=\"" << label_w + w + 6
      << "\" y=\"" << y + 14 << "\">" << fixed(r.millis(), 3) << " ms"
      << (r.count > 1 ? " (" + std::to_string(r.count) + ")" : "") << "</text></g>\n";
    y += row_h;
  }
  o << "</svg>\n";
  return o.str();
}

}  // namespace

std::string toHtml(const Solution& solution, const HtmlPage& page) {
  const PlanResult& r = solution.result;
  std::ostringstream o;
  o << "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n<title>" << escape(page.title)
    << "</title>\n<style>" << kStyle << "</style></head><body>\n<h1>" << escape(page.title) << "</h1>\n";
  o << "<table class=\"facts\">\n<tr><td>status</td><td>" << toString(r.status)
    << (r.stats.limit.empty() ? "" : " (" + escape(r.stats.limit) + " limit)") << "</td></tr>\n";
  if (r.status == PlanStatus::kSolved) {
    const PlanShape shape = r.plan.shape();
    o << "<tr><td>plan</td><td>" << shape.actions << " actions, " << shape.branches << " branches, " << shape.leaves
      << " leaves, depth " << shape.depth << "</td></tr>\n";
  }
  o << "<tr><td>search</td><td>" << escape(r.stats.search.empty() ? toString(solution.search) : r.stats.search) << ": "
    << r.stats.expanded << " expanded, " << r.stats.generated << " generated, " << fixed(r.stats.time_ms, 1)
    << " ms</td></tr>\n";
  for (const auto& [label, text] : page.facts)
    o << "<tr><td>" << escape(label) << "</td><td>" << escape(text) << "</td></tr>\n";
  for (const std::string& w : solution.warnings) o << "<tr><td>warning</td><td>" << escape(w) << "</td></tr>\n";
  o << "</table>\n";

  o << "<h2>Plan</h2>\n";
  if (r.status == PlanStatus::kSolved) {
    o << "<p><input id=\"find\" type=\"search\" placeholder=\"find actions, e.g. pickUp or bottle2\"> <span "
         "id=\"hits\" class=\"count\"></span></p>\n";
    o << TreeWriter(r.plan).write();
  } else {
    o << "<p>No plan: " << toString(r.status) << ".</p>\n";
  }

  o << "<h2>Timing</h2>\n";
  if (solution.timing) {
    o << timingChart(*solution.timing);
  } else {
    o << "<p>No timing.</p>\n";
  }

  if (!solution.externs.empty()) {
    o << "<h2>Extern calls</h2>\n<table class=\"externs\"><tr><th>extern</th><th>calls</th><th>cache "
         "hits</th><th>ms</th></tr>\n";
    for (const ExternCount& e : solution.externs) {
      o << "<tr><td>" << escape(e.name) << "</td><td>" << e.calls << "</td><td>" << e.cache_hits << "</td><td>"
        << fixed(e.ms, 3) << "</td></tr>\n";
    }
    o << "</table>\n";
  }
  o << "<script>" << kScript << "</script>\n</body></html>\n";
  return o.str();
}

}  // namespace kvp::knowledge
