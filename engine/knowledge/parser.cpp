// The front door of the domain readers: which format a text is in, and a
// domain and problem from files or texts in any of them (KVP notation in
// kvp_parser.cpp, PKS XML in pks_reader.cpp, PDDL in pddl.cpp).

#include "knowledge/parser.h"

#include <cctype>
#include <fstream>
#include <sstream>

#include "knowledge/kvp_parser.h"
#include "knowledge/pddl.h"
#include "knowledge/pks_reader.h"

namespace kvp::knowledge {

Format detectFormat(std::string_view text) {
  if (looksLikePddl(text)) return Format::kPddl;
  std::size_t i = 0;
  while (true) {
    while (i < text.size() && std::isspace(static_cast<unsigned char>(text[i]))) ++i;
    if (text.substr(i, 2) == "<?") {
      i = text.find("?>", i);
      if (i == std::string_view::npos) return Format::kKvp;
      i += 2;
    } else if (text.substr(i, 4) == "<!--") {
      i = text.find("-->", i);
      if (i == std::string_view::npos) return Format::kKvp;
      i += 3;
    } else {
      break;
    }
  }
  if (text.substr(i, 4) != "<pks") return Format::kKvp;
  char after = i + 4 < text.size() ? text[i + 4] : '\0';
  return (after == '>' || std::isspace(static_cast<unsigned char>(after))) ? Format::kPks : Format::kKvp;
}

std::optional<Problem> parseInto(Domain& domain, std::string_view text, const std::string& file) {
  Format format = detectFormat(text);
  if (format == Format::kPddl) return parsePddlInto(domain, text, file);
  if (format == Format::kPks) return detail::readPks(text, file, domain);
  return detail::KvpParser(tokenize(text, file), domain).parseFile();
}

std::string readTextFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw NotFoundError("cannot open '" + path + "'", Location{path, 0, 0, {}});
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw IoError("cannot read '" + path + "'", Location{path, 0, 0, {}});
  return ss.str();
}

Task parseTask(std::string_view domain_text, const std::string& domain_name,
               std::optional<std::string_view> problem_text, const std::string& problem_name) {
  Task task;
  std::optional<Problem> embedded = parseInto(task.domain, domain_text, domain_name);
  if (problem_text) {
    if (embedded) {
      throw ParseError("the domain file already holds problem '" + embedded->name +
                           "': give no problem file, or move that problem into its own file",
                       embedded->where);
    }
    std::optional<Problem> p = parseInto(task.domain, *problem_text, problem_name);
    if (!p)
      throw ParseError("no problem found (expected 'problem NAME ...' or <problem>)", Location{problem_name, 1, 1, {}});
    task.problem = std::move(*p);
  } else if (embedded) {
    task.problem = std::move(*embedded);
  } else {
    throw ParseError("no problem given: pass a problem file or add 'problem NAME ...' to the domain file",
                     Location{domain_name, 1, 1, {}});
  }
  if (!task.problem.goal && !task.domain.goal) {
    throw TypeError("problem " + task.problem.name + " has no goal (and its domain none)", task.problem.where);
  }
  return task;
}

Task loadTask(const std::string& domain_path, const std::optional<std::string>& problem_path) {
  std::string dt = readTextFile(domain_path);
  if (!problem_path) return parseTask(dt, domain_path);
  std::string pt = readTextFile(*problem_path);
  return parseTask(dt, domain_path, std::string_view(pt), *problem_path);
}

}  // namespace kvp::knowledge
