#include "knowledge/xml.h"

#include <cctype>

#include "knowledge/text_cursor.h"

namespace kvp::knowledge::detail {

const XmlElement* XmlElement::child(const std::string& n) const {
  for (const auto& c : children) {
    if (c.name == n) return &c;
  }
  return nullptr;
}

std::string XmlElement::attr(const std::string& n) const {
  for (const auto& [k, v] : attrs) {
    if (k == n) return v;
  }
  return "";
}

namespace {

class XmlReader {
 public:
  XmlReader(std::string_view text, std::string file) : c_(text, std::move(file)) {}

  XmlElement readDocument() {
    skipMisc();
    if (c_.peek() != '<') throw ParseError("expected an XML element", c_.here());
    XmlElement root = readElement();
    skipMisc();
    if (!c_.done()) throw ParseError("unexpected content after the root element </" + root.name + ">", c_.here());
    return root;
  }

 private:
  TextCursor c_;
  int depth_ = 0;  // elements open around the one being read

  // Moves past the next `close`.
  void skipPast(std::string_view close, const char* what) {
    Location open = c_.here();
    std::size_t end = c_.text().find(close, c_.offset());
    if (end == std::string_view::npos) throw ParseError(std::string("unterminated ") + what, open);
    c_.advance(end + close.size() - c_.offset());
  }
  void skipSpace() {
    while (!c_.done() && std::isspace(static_cast<unsigned char>(c_.peek()))) c_.advance();
  }
  void skipMisc() {
    while (true) {
      skipSpace();
      if (c_.startsWith("<?")) {
        skipPast("?>", "XML declaration");
      } else if (c_.startsWith("<!--")) {
        skipPast("-->", "XML comment");
      } else {
        return;
      }
    }
  }
  std::string readName() {
    std::size_t start = c_.offset();
    while (!c_.done() && (std::isalnum(static_cast<unsigned char>(c_.peek())) || c_.peek() == '_' || c_.peek() == '-'))
      c_.advance();
    if (start == c_.offset()) throw ParseError("expected an XML name", c_.here());
    return std::string(c_.text().substr(start, c_.offset() - start));
  }

  // After the element's name: attributes up to '>' (false) or '/>' (true: empty element).
  bool readAttributes(XmlElement& e) {
    while (true) {
      skipSpace();
      if (c_.startsWith("/>")) {
        c_.advance(2);
        return true;
      }
      if (c_.startsWith(">")) {
        c_.advance(1);
        return false;
      }
      Location at = c_.here();
      std::string key = readName();
      skipSpace();
      if (!c_.startsWith("=")) throw ParseError("expected '=' after attribute " + key, c_.here());
      c_.advance(1);
      skipSpace();
      if (c_.peek() != '"' && c_.peek() != '\'') {
        throw ParseError("expected a quoted value for attribute " + key, c_.here());
      }
      char q = c_.peek();
      c_.advance(1);
      std::size_t end = c_.text().find(q, c_.offset());
      if (end == std::string_view::npos) throw ParseError("unterminated attribute value", at);
      e.attrs.emplace_back(key, std::string(c_.text().substr(c_.offset(), end - c_.offset())));
      c_.advance(end - c_.offset() + 1);
    }
  }

  XmlElement readElement() {
    XmlElement e;
    e.where = c_.here();
    const NestingGuard level(depth_, e.where);
    c_.advance(1);  // '<'
    e.name = readName();
    const bool empty = readAttributes(e);
    e.text_start = c_.here();
    if (empty) return e;
    std::size_t content_start = c_.offset();
    while (true) {
      if (c_.done()) throw ParseError("element <" + e.name + "> is not closed", e.where);
      if (c_.startsWith("<!--")) {
        skipPast("-->", "XML comment");
      } else if (c_.startsWith("</")) {
        std::size_t content_end = c_.offset();
        Location close_at = c_.here();
        c_.advance(2);
        std::string n = readName();
        skipSpace();
        if (n != e.name || !c_.startsWith(">")) {
          throw ParseError("expected </" + e.name + ">, found </" + n + ">", close_at);
        }
        c_.advance(1);
        e.text = std::string(c_.text().substr(content_start, content_end - content_start));
        return e;
      } else if (c_.startsWith("<")) {
        e.children.push_back(readElement());
      } else {
        c_.advance(1);
      }
    }
  }
};

}  // namespace

XmlElement readXml(std::string_view text, const std::string& file) { return XmlReader(text, file).readDocument(); }

// Entities become spaces-padded characters so that columns stay right.
std::string decodeEntities(std::string text) {
  const std::pair<const char*, char> table[] = {
      {"&amp;", '&'}, {"&lt;", '<'}, {"&gt;", '>'}, {"&quot;", '"'}, {"&apos;", '\''}};
  for (const auto& [ent, ch] : table) {
    std::size_t n = std::string(ent).size();
    for (std::size_t p = text.find(ent); p != std::string::npos; p = text.find(ent, p + 1)) {
      text.replace(p, n, std::string(1, ch) + std::string(n - 1, ' '));
    }
  }
  return text;
}

}  // namespace kvp::knowledge::detail
