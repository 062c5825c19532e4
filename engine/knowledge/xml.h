#pragma once
// The small XML reader under the PKS front end (pks_reader.h): elements,
// attributes, comments and the XML declaration; no namespaces, no DTDs. An
// element keeps its raw content text, so that the formulas inside PKS
// elements are tokenized where they stand and errors point into the file.

#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "core/error.h"

namespace kvp::knowledge::detail {

struct XmlElement {
  std::string name;
  std::vector<std::pair<std::string, std::string>> attrs;
  std::string text;     // raw content (children included)
  Location text_start;  // where `text` begins
  Location where;       // where the start tag begins
  std::vector<XmlElement> children;

  // The first child named `n`, or null.
  const XmlElement* child(const std::string& n) const;
  // The value of attribute `n`, or "".
  std::string attr(const std::string& n) const;
};

// The root element of `text`. Throws ParseError with file:line:column.
XmlElement readXml(std::string_view text, const std::string& file);

// The five predefined entities replaced by their character padded with
// spaces to the entity's length, so that columns after them stay right.
std::string decodeEntities(std::string text);

}  // namespace kvp::knowledge::detail
