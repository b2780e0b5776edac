// The YAML of OpenCV's calibration files, read in one pass (perfuse/capture/opencv_yaml.h says which
// subset and why).
#include "perfuse/capture/opencv_yaml.h"

#include <charconv>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <unordered_set>

#include <fmt/format.h>

#include "perfuse/base/error.h"
#include "perfuse/base/input_limits.h"

namespace perfuse::capture {

namespace {

using Kind = OpencvYamlNode::Kind;
using Node = detail::OpencvYamlEntry;

bool is_key_start(char c) {
  return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || c == '_';
}
bool is_key_char(char c) {
  return is_key_start(c) || (c >= '0' && c <= '9') || c == '-';
}
bool is_blank(char c) {
  return c == ' ' || c == '\t';
}

// A plain scalar that spells an integer: an optional sign, then digits only.
bool is_integer_token(std::string_view token) {
  if (!token.empty() && (token[0] == '+' || token[0] == '-')) token.remove_prefix(1);
  if (token.empty()) return false;
  for (char c : token) {
    if (c < '0' || c > '9') return false;
  }
  return true;
}

std::optional<std::int64_t> integer_value(std::string_view token) {
  if (!is_integer_token(token)) return std::nullopt;
  if (token[0] == '+') token.remove_prefix(1);
  std::int64_t value = 0;
  const auto [end, error] = std::from_chars(token.data(), token.data() + token.size(), value);
  if (error != std::errc() || end != token.data() + token.size()) return std::nullopt;
  return value;
}

// A plain scalar as a number, as OpenCV reads it: strtod over the whole token (decimal only: no hex, no
// "inf" or "nan" words) or OpenCV's spellings of infinity and NaN.
std::optional<double> number_value(std::string_view token) {
  for (std::string_view nan : {".nan", ".NaN", ".Nan", ".NAN"}) {
    if (token == nan) return std::numeric_limits<double>::quiet_NaN();
  }
  for (std::string_view sign : {"", "+", "-"}) {
    for (std::string_view inf : {".inf", ".Inf", ".INF"}) {
      if (token.size() == sign.size() + inf.size() && token.substr(0, sign.size()) == sign &&
          token.substr(sign.size()) == inf)
        return sign == "-" ? -HUGE_VAL : HUGE_VAL;
    }
  }
  if (token.empty()) return std::nullopt;
  for (char c : token) {
    if (!((c >= '0' && c <= '9') || c == '.' || c == 'e' || c == 'E' || c == '+' || c == '-'))
      return std::nullopt;
  }
  const std::string copy(token);
  char* end = nullptr;
  const double value = std::strtod(copy.c_str(), &end);
  if (end != copy.c_str() + copy.size()) return std::nullopt;
  return value;
}

// A double-quoted scalar's inside with its escapes resolved; nothing for an escape outside the subset.
std::optional<std::string> unescaped(std::string_view inside) {
  std::string out;
  out.reserve(inside.size());
  for (std::size_t i = 0; i < inside.size(); ++i) {
    if (inside[i] != '\\') {
      out += inside[i];
      continue;
    }
    if (++i == inside.size()) return std::nullopt;
    switch (inside[i]) {
      case '"':
        out += '"';
        break;
      case '\\':
        out += '\\';
        break;
      case '/':
        out += '/';
        break;
      case 'n':
        out += '\n';
        break;
      case 't':
        out += '\t';
        break;
      case 'r':
        out += '\r';
        break;
      default:
        return std::nullopt;
    }
  }
  return out;
}

// A plain integer with a leading zero ("010", "-07"): OpenCV reads it as octal.
bool has_leading_zero(std::string_view token) {
  if (!is_integer_token(token)) return false;
  if (token[0] == '+' || token[0] == '-') token.remove_prefix(1);
  return token.size() > 1 && token[0] == '0';
}

// One scalar of a flow sequence: its text (a quoted one's inside), whether it was quoted, its line.
struct FlowItem {
  std::string_view text;
  char quote = 0;  // 0, '"' or '\''
  int line = 0;
};

// Space, newlines and comments between a flow sequence's items, from `p`: returns where the next token
// starts (`line` follows the newlines crossed).
inline std::size_t skip_flow_space(std::string_view text, std::size_t p, int& line) {
  while (p < text.size()) {
    const char c = text[p];
    if (c == '\n') {
      ++line, ++p;
    } else if (c == ' ' || c == '\t' || c == '\r') {
      ++p;
    } else if (c == '#') {
      while (p < text.size() && text[p] != '\n')
        ++p;
    } else {
      break;
    }
  }
  return p;
}

// A quoted item of a flow sequence whose opening quote is at `p`: fills `found` and returns the offset
// just past its closing quote.
template <class Fail>
std::size_t scan_quoted_item(std::string_view text, std::size_t p, int line, FlowItem& found, Fail&& fail) {
  const char c = text[p];
  const std::size_t begin = p + 1;
  std::size_t q = begin;
  for (; q < text.size() && text[q] != '\n'; ++q) {
    if (c == '"' && text[q] == '\\') {
      ++q;
      if (q == text.size() || text[q] == '\n') break;
    } else if (text[q] == c) {
      if (c == '\'' && q + 1 < text.size() && text[q + 1] == '\'') {
        ++q;  // '' is a quote inside single quotes
        continue;
      }
      break;
    }
  }
  if (q >= text.size() || text[q] != c)
    fail(line, fmt::format("expected the closing {} on the same line", c));
  found.text = text.substr(begin, q - begin);
  found.quote = c;
  if (c == '"' && !unescaped(found.text))
    fail(line, "an escape other than \\\" \\\\ \\/ \\n \\t \\r in a quoted string");
  return q + 1;
}

// A plain item of a flow sequence starting at `p`: fills `found` (its blanks trimmed) and returns where it
// stops (at ',', ']', a comment or the line's end).
template <class Fail>
std::size_t scan_plain_item(std::string_view text, std::size_t p, int line, FlowItem& found, Fail&& fail) {
  const char c = text[p];
  if (std::string_view("&*!|>%@`}").find(c) != std::string_view::npos)
    fail(line, fmt::format("a value in [ … ] starts with '{}' (anchors, tags and the like are not read)", c));
  const std::size_t begin = p;
  while (p < text.size() && text[p] != ',' && text[p] != ']' && text[p] != '\n' && text[p] != '\r' &&
         !(text[p] == '#' && is_blank(text[p - 1]))) {
    // A plain value in [ … ] holds no brackets or braces and no "key: value" (YAML's flow rules).
    if (text[p] == '[' || text[p] == '{' || text[p] == '}')
      fail(line,
           fmt::format("'{}' inside a value in [ … ] (nested sequences and maps are not read)", text[p]));
    if (text[p] == ':' &&
        (p + 1 == text.size() || std::string_view(" \t\r\n,]").find(text[p + 1]) != std::string_view::npos))
      fail(line, "a key: value in [ … ] (flow maps are not read; values only)");
    ++p;
  }
  std::size_t end = p;
  while (end > begin && is_blank(text[end - 1]))
    --end;
  found.text = text.substr(begin, end - begin);
  if (has_leading_zero(found.text))
    fail(line, fmt::format("the integer {} has a leading zero (OpenCV would read it as octal): write it "
                           "in decimal",
                           found.text));
  return p;
}

// The flow sequence whose '[' is at `open` of `text`, item by item: calls `item(FlowItem)` for each and
// returns the offset just past its ']' (`line` follows the newlines crossed). Throws through `fail(line,
// message)` on anything outside the subset; scanning the same text again cannot fail.
template <class Item, class Fail>
std::size_t scan_flow_sequence(std::string_view text, std::size_t open, int& line, Item&& item, Fail&& fail) {
  const int open_line = line;
  std::size_t p = open + 1;
  bool expect_item = false;  // after a ','
  bool any = false;
  for (;;) {
    p = skip_flow_space(text, p, line);
    if (p == text.size())
      fail(line, fmt::format("expected ']' to close the sequence opened on line {}", open_line));
    const char c = text[p];
    if (c == ']') {
      if (expect_item) fail(line, "expected a value after ',' (no trailing comma before ']')");
      return p + 1;
    }
    if (any && !expect_item) {
      if (c != ',') fail(line, fmt::format("expected ',' or ']' in the sequence, found '{}'", c));
      ++p;
      expect_item = true;
      continue;
    }
    if (c == ',') fail(line, "expected a value before ','");
    if (c == '[' || c == '{') fail(line, "nested sequences and maps in [ … ] are not read (values only)");
    FlowItem found;
    found.line = line;
    p = (c == '"' || c == '\'') ? scan_quoted_item(text, p, line, found, fail)
                                : scan_plain_item(text, p, line, found, fail);
    item(found);
    any = true;
    expect_item = false;
  }
}

class Parser {
 public:
  Parser(std::string_view text, const std::string& origin, std::vector<Node>& nodes)
      : text_(text), origin_(origin), nodes_(nodes) {
    // Each node 32 bytes: no more of them than the text limit holds (a rig's file has a few hundred).
    max_nodes_ = std::max<std::uint64_t>(16, input_limits().text_bytes / sizeof(Node));
  }

  void parse() {
    check_characters();
    nodes_.clear();
    nodes_.emplace_back();  // the root map, opened by the first content line
    nodes_[0].kind = Kind::kMap;
    nodes_[0].line = 1;
    header();
    while (position_ < text_.size()) {
      ++line_;
      std::size_t end = text_.find('\n', position_);
      if (end == std::string_view::npos) end = text_.size();
      std::size_t content_end = end;
      if (content_end > position_ && text_[content_end - 1] == '\r') --content_end;
      position_ = content_line(position_, content_end);
      if (position_ < end) position_ = end;
      if (position_ < text_.size()) ++position_;  // the '\n'
    }
    close_pending();
  }

 private:
  struct Open {
    std::uint32_t node;
    int indent;
    std::uint32_t last_child = 0;
    std::unordered_set<std::string_view> keys;  // a map's keys so far
  };
  struct Pending {
    std::uint32_t node;
    int indent;  // its children are indented more
  };

  [[noreturn]] void fail(int line, const std::string& message) const {
    throw Error(ErrorCode::kFileRead, fmt::format("{}:{}: {}", origin_, line, message));
  }

  void check_characters() const {
    int line = 1;
    for (std::size_t i = 0; i < text_.size(); ++i) {
      const unsigned char c = static_cast<unsigned char>(text_[i]);
      if (c == '\n') {
        ++line;
      } else if ((c < 0x20 && c != '\t' && !(c == '\r' && i + 1 < text_.size() && text_[i + 1] == '\n')) ||
                 c == 0x7f) {
        fail(line, fmt::format("a control character (byte 0x{:02x}): expected text", c));
      }
    }
  }

  // Line 1: %YAML:1.x or %YAML 1.x.
  void header() {
    std::size_t end = text_.find('\n');
    if (end == std::string_view::npos) end = text_.size();
    std::string_view first = text_.substr(0, end);
    if (!first.empty() && first.back() == '\r') first.remove_suffix(1);
    while (!first.empty() && is_blank(first.back()))
      first.remove_suffix(1);
    const auto starts = [&](std::string_view prefix) { return text_.substr(0, prefix.size()) == prefix; };
    if (starts("<?xml") || starts("<opencv_storage"))
      fail(1,
           "an OpenCV XML file: Perfuse reads OpenCV's YAML (expected the header %YAML:1.0; cv::FileStorage "
           "writes YAML to a .yml or .yaml name)");
    bool good = first.size() > 8 && first.substr(0, 5) == "%YAML" && (first[5] == ':' || first[5] == ' ') &&
                first.substr(6, 2) == "1.";
    for (std::size_t i = 8; good && i < first.size(); ++i)
      good = first[i] >= '0' && first[i] <= '9';
    if (!good) fail(1, "expected the header %YAML:1.0 (the first line of an OpenCV YAML file)");
    line_ = 1;
    position_ = end < text_.size() ? end + 1 : end;
  }

  std::uint32_t new_node(Kind kind, int line) {
    if (nodes_.size() >= max_nodes_)
      fail(line,
           fmt::format("more than {} keys, items and values, whose nodes would pass the limit of {} for a "
                       "text input (PERFUSE_MAX_TEXT_BYTES)",
                       max_nodes_, byte_size_text(input_limits().text_bytes)));
    nodes_.emplace_back();
    nodes_.back().kind = kind;
    nodes_.back().line = static_cast<std::uint32_t>(line);
    return static_cast<std::uint32_t>(nodes_.size() - 1);
  }

  void append(Open& parent, std::uint32_t child) {
    if (parent.last_child == 0) {
      nodes_[parent.node].first_child = child;
    } else {
      nodes_[parent.last_child].next_sibling = child;
    }
    parent.last_child = child;
  }

  static std::uint32_t offset(std::size_t value) { return static_cast<std::uint32_t>(value); }

  // The rest of a line from `p` is blank or a comment.
  bool rest_is_empty(std::size_t p, std::size_t end) const {
    while (p < end && is_blank(text_[p]))
      ++p;
    return p == end || text_[p] == '#';
  }

  // "- " or a lone "-" at `p`.
  bool is_item(std::size_t p, std::size_t end) const {
    return text_[p] == '-' && (p + 1 == end || is_blank(text_[p + 1]));
  }

  // A key then ':' then a blank or the end, at `p`; returns the offset of the ':'.
  std::optional<std::size_t> key_at(std::size_t p, std::size_t end) const {
    if (p >= end || !is_key_start(text_[p])) return std::nullopt;
    std::size_t q = p + 1;
    while (q < end && is_key_char(text_[q]))
      ++q;
    if (q < end && text_[q] == ':' && (q + 1 == end || is_blank(text_[q + 1]))) return q;
    return std::nullopt;
  }

  void close_pending() {
    if (!pending_) return;
    const Node& node = nodes_[pending_->node];
    if (node.tag_size > 0)
      fail(static_cast<int>(node.line),
           fmt::format("the tag !!{} needs its map on the lines below, indented more",
                       text_.substr(node.value_offset, node.tag_size)));
    pending_.reset();
  }

  // One line from `begin` (its indentation included) to `end` (before "\r\n"); returns where the line's
  // content ended (past `end` when a flow sequence ran over more lines).
  std::size_t content_line(std::size_t begin, std::size_t end) {
    std::size_t p = begin;
    while (p < end && text_[p] == ' ')
      ++p;
    if (p < end && text_[p] == '\t') {
      if (rest_is_empty(p, end)) return end;
      fail(line_, "a tab in the indentation (YAML indents with spaces)");
    }
    if (rest_is_empty(p, end)) return end;
    const std::string_view content = text_.substr(p, end - p);
    const int indent = static_cast<int>(p - begin);
    if (ended_) fail(line_, "text after the end of the document (...)");
    if (indent == 0 && (content == "---" || content.substr(0, 4) == "--- ")) {
      if (started_ || seen_start_ || !rest_is_empty(p + 3, end))
        fail(line_, "expected one document: '---' only once, before the first key");
      seen_start_ = true;
      return end;
    }
    if (indent == 0 && (content == "..." || content.substr(0, 4) == "... ") && rest_is_empty(p + 3, end)) {
      close_pending();
      ended_ = true;
      return end;
    }
    if (content[0] == '%') fail(line_, "a directive after the first line (expected one %YAML header)");
    if (pending_) {
      if (indent > pending_->indent) {
        Node& node = nodes_[pending_->node];
        node.kind = is_item(p, end) ? Kind::kSequence : Kind::kMap;
        stack_.push_back(Open{pending_->node, indent, 0, {}});
        pending_.reset();
      } else {
        close_pending();
      }
    }
    if (!started_) {
      if (is_item(p, end)) fail(line_, "expected key: value (the top level of an OpenCV file is a map)");
      started_ = true;
      nodes_[0].line = static_cast<std::uint32_t>(line_);
      stack_.push_back(Open{0, indent, 0, {}});
    }
    while (stack_.size() > 1 && stack_.back().indent > indent)
      stack_.pop_back();
    if (stack_.back().indent != indent)
      fail(line_, fmt::format("indented by {} spaces, expected {} (as the block it belongs to)", indent,
                              stack_.back().indent));
    Open& top = stack_.back();
    if (nodes_[top.node].kind == Kind::kSequence) {
      if (!is_item(p, end))
        fail(line_, "expected a sequence item \"- …\" (aligned with the items above, or less indented)");
      return sequence_item(top, p, end, indent);
    }
    if (is_item(p, end))
      fail(line_,
           "expected key: value, found a sequence item (a sequence's items are indented more than its key)");
    return map_entry(top, p, end, indent);
  }

  std::size_t map_entry(Open& map, std::size_t p, std::size_t end, int indent) {
    const auto colon = key_at(p, end);
    if (!colon)
      fail(line_,
           "expected key: value (a key of letters, digits, '_' and '-' starting with a letter or '_', "
           "then ': ')");
    const std::string_view key = text_.substr(p, *colon - p);
    if (!map.keys.insert(key).second) fail(line_, fmt::format("key \"{}\" repeats in the same map", key));
    const std::uint32_t node = new_node(Kind::kEmpty, line_);
    nodes_[node].key_offset = offset(p);
    nodes_[node].key_size = static_cast<std::uint32_t>(key.size());
    append(map, node);
    return value(node, *colon + 1, end, indent);
  }

  std::size_t sequence_item(Open& sequence, std::size_t p, std::size_t end, int indent) {
    const std::uint32_t node = new_node(Kind::kEmpty, line_);
    append(sequence, node);
    std::size_t q = p + 1;
    while (q < end && is_blank(text_[q]))
      ++q;
    if (rest_is_empty(q, end)) {
      pending_ = Pending{node, indent};
      return end;
    }
    if (is_item(q, end)) fail(line_, "a sequence in a sequence (\"- -\") is not read");
    if (key_at(q, end)) {  // "- key: value": a map whose keys align with this one
      nodes_[node].kind = Kind::kMap;
      const int key_indent = indent + static_cast<int>(q - p);
      stack_.push_back(Open{node, key_indent, 0, {}});
      return map_entry(stack_.back(), q, end, key_indent);
    }
    return value(node, q, end, indent);
  }

  // The value of `node` from `p` on its line (after "key:" or "- "); `indent`: its children's must be more.
  // Returns where the node's text ends (its line's end, or past a flow sequence's line).
  std::size_t value(std::uint32_t node, std::size_t p, std::size_t end, int indent) {
    while (p < end && is_blank(text_[p]))
      ++p;
    if (rest_is_empty(p, end)) {
      pending_ = Pending{node, indent};
      return end;
    }
    const char c = text_[p];
    if (c == '!') return tag_value(node, p, end, indent);
    if (c == '[') return flow_value(node, p);
    if (c == '"' || c == '\'') return quoted_value(node, p, end);
    return plain_value(node, p, end);
  }

  // A tag (!!name) alone after the key: its map follows on the lines below.
  std::size_t tag_value(std::uint32_t node, std::size_t p, std::size_t end, int indent) {
    Node& n = nodes_[node];
    std::size_t q = p + 2;
    while (q < end && is_key_char(text_[q]))
      ++q;
    if (text_.substr(p, 2) != "!!" || q == p + 2 || q - p - 2 > 1000 || !rest_is_empty(q, end))
      fail(line_, "expected a tag !!name alone after the key (such as !!opencv-matrix, with its map below)");
    n.value_offset = offset(p + 2);
    n.tag_size = static_cast<std::uint16_t>(q - p - 2);
    pending_ = Pending{node, indent};
    return end;
  }

  // A flow sequence [ … ], over as many lines as it takes.
  std::size_t flow_value(std::uint32_t node, std::size_t p) {
    Node& n = nodes_[node];
    n.kind = Kind::kSequence;
    n.flow = true;
    n.value_offset = offset(p);
    const std::size_t after = scan_flow_sequence(
        text_, p, line_, [](const FlowItem&) {},
        [this](int line, const std::string& message) { fail(line, message); });
    n.value_size = offset(after - p);
    // The rest of the line where ']' was.
    std::size_t line_end = text_.find('\n', after);
    if (line_end == std::string_view::npos) line_end = text_.size();
    std::size_t content_end = line_end;
    if (content_end > after && text_[content_end - 1] == '\r') --content_end;
    if (!rest_is_empty(after, content_end)) fail(line_, "expected the end of the line after ']'");
    return line_end;
  }

  // A quoted string, closed on its line.
  std::size_t quoted_value(std::uint32_t node, std::size_t p, std::size_t end) {
    const char c = text_[p];
    Node& n = nodes_[node];
    std::size_t q = p + 1;
    for (; q < end; ++q) {
      if (c == '"' && text_[q] == '\\') {
        ++q;
      } else if (text_[q] == c) {
        if (c == '\'' && q + 1 < end && text_[q + 1] == '\'') {
          ++q;
          continue;
        }
        break;
      }
    }
    if (q >= end) fail(line_, fmt::format("expected the closing {} on the same line", c));
    n.kind = Kind::kString;
    n.value_offset = offset(p + 1);
    n.value_size = offset(q - p - 1);
    n.flow = c == '\'';  // for a string: single-quoted
    if (c == '"' && !unescaped(text_.substr(p + 1, q - p - 1)))
      fail(line_, "an escape other than \\\" \\\\ \\/ \\n \\t \\r in a quoted string");
    if (!rest_is_empty(q + 1, end))
      fail(line_, fmt::format("expected the end of the line after the closing {}", c));
    return end;
  }

  // A plain scalar (its comment and trailing blanks dropped), or a refusal of what the subset does not read.
  std::size_t plain_value(std::uint32_t node, std::size_t p, std::size_t end) {
    const char c = text_[p];
    Node& n = nodes_[node];
    if (c == '{') fail(line_, "a flow map { … } is not read: write its keys on lines of their own, indented");
    if (c == '-' && (p + 1 == end || is_blank(text_[p + 1])))
      fail(line_, "a sequence item on the line of its key: put the items on the lines below, indented more");
    if (std::string_view("&*|>%@`]},").find(c) != std::string_view::npos)
      fail(line_, fmt::format("a value starting with '{}' (anchors, aliases, block scalars and the like are "
                              "not read)",
                              c));
    std::size_t q = p;
    while (q < end && !(text_[q] == '#' && is_blank(text_[q - 1])))
      ++q;
    while (q > p && is_blank(text_[q - 1]))
      --q;
    const std::string_view scalar = text_.substr(p, q - p);
    if (has_leading_zero(scalar))
      fail(line_,
           fmt::format("the integer {} has a leading zero (OpenCV would read it as octal): write it in "
                       "decimal",
                       scalar));
    n.kind = Kind::kScalar;
    n.value_offset = offset(p);
    n.value_size = offset(q - p);
    return end;
  }

  std::string_view text_;
  const std::string& origin_;
  std::vector<Node>& nodes_;
  std::uint64_t max_nodes_ = 0;
  std::size_t position_ = 0;
  int line_ = 0;
  bool started_ = false, seen_start_ = false, ended_ = false;
  std::vector<Open> stack_;
  std::optional<Pending> pending_;
};

}  // namespace

OpencvYamlDocument::OpencvYamlDocument(std::string text, std::string origin)
    : text_(std::move(text)), origin_(std::move(origin)) {
  if (text_.size() >= std::numeric_limits<std::uint32_t>::max())
    throw Error(ErrorCode::kFileRead, fmt::format("{}: {}, more than the 4 GiB an OpenCV YAML file may have",
                                                  origin_, byte_size_text(text_.size())));
  Parser(text_, origin_, nodes_).parse();
}

OpencvYamlDocument read_opencv_yaml(const std::filesystem::path& path) {
  if (!std::filesystem::exists(path))
    throw Error(ErrorCode::kFileNotFound, fmt::format("{}: no such file", path.string()));
  check_text_file_size(path);
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(ErrorCode::kFileRead, fmt::format("{}: cannot be read", path.string()));
  // Read whole into a string of the file's size (the file once in memory, no growth by doubling).
  std::error_code error;
  const std::uintmax_t size = std::filesystem::file_size(path, error);
  if (error) throw Error(ErrorCode::kFileRead, fmt::format("{}: cannot be read", path.string()));
  std::string text(static_cast<std::size_t>(size), '\0');
  in.read(text.data(), static_cast<std::streamsize>(text.size()));
  if (in.bad()) throw Error(ErrorCode::kFileRead, fmt::format("{}: cannot be read", path.string()));
  text.resize(static_cast<std::size_t>(in.gcount()));
  return OpencvYamlDocument(std::move(text), path.string());
}

const detail::OpencvYamlEntry& OpencvYamlNode::entry() const {
  return document_->nodes_[index_];
}

std::string_view OpencvYamlNode::raw() const {
  return std::string_view(document_->text_).substr(entry().value_offset, entry().value_size);
}

OpencvYamlNode::Kind OpencvYamlNode::kind() const {
  return entry().kind;
}

int OpencvYamlNode::line() const {
  return static_cast<int>(entry().line);
}

std::string OpencvYamlNode::where() const {
  return fmt::format("{}:{}", document_->origin_, line());
}

std::string_view OpencvYamlNode::key() const {
  return std::string_view(document_->text_).substr(entry().key_offset, entry().key_size);
}

std::string_view OpencvYamlNode::tag() const {
  return std::string_view(document_->text_).substr(entry().value_offset, entry().tag_size);
}

std::optional<OpencvYamlNode> OpencvYamlNode::find(std::string_view wanted) const {
  if (!is_map()) return std::nullopt;
  for (std::uint32_t child = entry().first_child; child != 0; child = document_->nodes_[child].next_sibling) {
    const OpencvYamlNode node(document_, child);
    if (node.key() == wanted) return node;
  }
  return std::nullopt;
}

std::vector<OpencvYamlNode> OpencvYamlNode::children() const {
  std::vector<OpencvYamlNode> out;
  for (std::uint32_t child = entry().first_child; child != 0; child = document_->nodes_[child].next_sibling)
    out.push_back(OpencvYamlNode(document_, child));
  return out;
}

namespace {

// Rescans a flow sequence node already checked by the parser.
template <class Item>
void flow_items(const std::string& text, const Node& node, Item&& item) {
  int line = static_cast<int>(node.line);
  scan_flow_sequence(std::string_view(text), node.value_offset, line, item,
                     [](int, const std::string& message) {
                       throw Error(ErrorCode::kInternal, "OpenCV YAML flow sequence rescanned: " + message);
                     });
}

}  // namespace

std::size_t OpencvYamlNode::size() const {
  if (!is_sequence()) return 0;
  std::size_t count = 0;
  if (entry().flow) {
    flow_items(document_->text_, entry(), [&](const FlowItem&) { ++count; });
  } else {
    for (std::uint32_t child = entry().first_child; child != 0; child = document_->nodes_[child].next_sibling)
      ++count;
  }
  return count;
}

std::optional<std::int64_t> OpencvYamlNode::integer() const {
  if (kind() != Kind::kScalar) return std::nullopt;
  return integer_value(raw());
}

std::optional<double> OpencvYamlNode::number() const {
  if (kind() != Kind::kScalar) return std::nullopt;
  return number_value(raw());
}

std::optional<std::string> OpencvYamlNode::text() const {
  const std::string_view written = raw();
  if (kind() == Kind::kScalar) return std::string(written);
  if (kind() != Kind::kString) return std::nullopt;
  if (!entry().flow) return unescaped(written);
  std::string out;  // single-quoted: '' is a quote
  for (std::size_t i = 0; i < written.size(); ++i) {
    out += written[i];
    if (written[i] == '\'') ++i;
  }
  return out;
}

OpencvMatrix OpencvYamlNode::matrix() const {
  const std::string name = fmt::format("{}: key \"{}\"", where(), key());
  const auto bad = [&](const std::string& message) {
    throw Error(ErrorCode::kFileRead, name + ": " + message);
  };
  if (!is_map() || tag() != "opencv-matrix")
    bad("expected an !!opencv-matrix (the tag, then rows, cols, dt and data indented below it)");
  std::optional<OpencvYamlNode> rows, cols, dt, data;
  for (const OpencvYamlNode& child : children()) {
    const std::string_view k = child.key();
    std::optional<OpencvYamlNode>* slot = k == "rows"   ? &rows
                                          : k == "cols" ? &cols
                                          : k == "dt"   ? &dt
                                          : k == "data" ? &data
                                                        : nullptr;
    if (!slot)
      bad(fmt::format("line {}: key \"{}\" in an opencv-matrix (expected rows, cols, dt, data)", child.line(),
                      k));
    *slot = child;
  }
  if (!rows || !cols || !dt || !data) bad("an opencv-matrix needs rows, cols, dt and data");
  OpencvMatrix matrix;
  for (auto [node, size] : {std::pair{&*rows, &matrix.rows}, std::pair{&*cols, &matrix.cols}}) {
    const auto value = node->integer();
    if (!value || *value < 0 || *value > std::numeric_limits<int>::max())
      bad(fmt::format("line {}: {} must be an integer 0 … {}", node->line(), node->key(),
                      std::numeric_limits<int>::max()));
    *size = static_cast<int>(*value);
  }
  const auto type = dt->text();
  std::string_view t = type ? std::string_view(*type) : std::string_view();
  if (t.size() == 2 && t[0] == '1') t.remove_prefix(1);
  if (t.size() != 1 || std::string_view("ucwsifd").find(t[0]) == std::string_view::npos)
    bad(fmt::format("line {}: dt \"{}\", expected one channel of u, c, w, s, i, f or d", dt->line(),
                    type.value_or("")));
  matrix.type = t[0];
  const Node& data_node = data->entry();
  if (!data->is_sequence() || !data_node.flow) bad(fmt::format("line {}: data must be [ … ]", data->line()));
  const std::size_t count = data->size();
  const std::uint64_t declared = std::uint64_t(matrix.rows) * std::uint64_t(matrix.cols);
  if (count != declared)
    bad(fmt::format("data has {} values, rows × cols = {} × {} = {}", count, matrix.rows, matrix.cols,
                    declared));
  matrix.values.reserve(count);
  // Each value as OpenCV holds it in the declared type.
  const auto range = [](char c) -> std::pair<double, double> {
    switch (c) {
      case 'u':
        return {0, 255};
      case 'c':
        return {-128, 127};
      case 'w':
        return {0, 65535};
      case 's':
        return {-32768, 32767};
      default:
        return {double(std::numeric_limits<std::int32_t>::min()),
                double(std::numeric_limits<std::int32_t>::max())};
    }
  };
  flow_items(document_->text_, data_node, [&](const FlowItem& item) {
    const auto value = item.quote ? std::nullopt : number_value(item.text);
    if (!value) bad(fmt::format("line {}: data value \"{}\" is not a number", item.line, item.text));
    if (matrix.type == 'd') {
      matrix.values.push_back(*value);
    } else if (matrix.type == 'f') {
      matrix.values.push_back(static_cast<double>(static_cast<float>(*value)));
    } else {
      const auto [low, high] = range(matrix.type);
      const auto integer = integer_value(item.text);
      if (!integer || double(*integer) < low || double(*integer) > high)
        bad(fmt::format("line {}: data value {} is not an integer {} … {} (dt {})", item.line, item.text, low,
                        high, matrix.type));
      matrix.values.push_back(static_cast<double>(*integer));
    }
  });
  return matrix;
}

}  // namespace perfuse::capture
