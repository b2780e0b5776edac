// perfuse/capture/opencv_yaml.h — the YAML of OpenCV's calibration files (cv::FileStorage), read by a
// parser of Perfuse's own (docs/input_formats.md).
//
// Why not cv::FileStorage: its parser hung 14 s on a 428-byte mangled header and allocated what mangled
// matrices declared (tests/fuzz/opencv_rig, issue 26); no check of ours can bound a parser we do not own.
// This one reads in one pass, in time and memory linear in the file: the text once, plus one 32-byte node
// per key, sequence item or value, at most as many bytes of nodes as the text limit
// (PERFUSE_MAX_TEXT_BYTES, perfuse/base/input_limits.h), no recursion.
//
// The subset read is what cv::FileStorage writes and what calibration files written by hand use:
//   - the header `%YAML:1.0` (or `%YAML 1.0`, any 1.x) on the first line, then optionally `---`, and
//     optionally `...` at the end (only blank lines and comments after it);
//   - block maps `key: value` nested by indentation (spaces; a tab in the indentation is refused), keys
//     of letters, digits, `_` and `-` starting with a letter or `_`, no key twice in one map;
//   - block sequences of `-` items, indented more than their key: `-` alone with the item's map on the
//     lines below (as OpenCV writes it) or `- key: value` with the map's next keys aligned with `key`;
//   - scalars: plain (to the end of the line or a ` #` comment, trailing spaces dropped), "double
//     quoted" (escapes \" \\ \/ \n \t \r) or 'single quoted' ('' is a quote); flow sequences `[ a, b ]`
//     of such scalars over any number of lines (OpenCV's `data: [ … ]`);
//   - tags `!!name` before a block map (`!!opencv-matrix`: rows, cols, dt, data; read by matrix());
//   - comments from `#` (at the start of a line or after a space) to the end of the line.
// Refused, with an Error(kFileRead) "FILE:LINE: …" naming what was expected: anything else, among it flow
// maps `{ }`, anchors and aliases, block scalars `|` `>`, several documents, a key with no `:`, and an
// integer with a leading zero (OpenCV reads `010` as octal 8; write it in decimal).
//
// A plain scalar is a number when it spells one in full (strtod; `.Inf`, `-.Inf`, `.NaN` as OpenCV writes
// them), an integer when it has no `.`, `e` or `E`; quoted scalars are always strings.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace perfuse::capture {

class OpencvYamlDocument;

enum class OpencvYamlKind : std::uint8_t {
  kEmpty,   // a key or `-` with nothing after it or below it
  kScalar,  // plain: a number or a string
  kString,  // quoted: always a string
  kMap,
  kSequence,  // block (`-` items) or flow (`[ … ]`)
};

namespace detail {
// One parsed node, as offsets into the document's text (opencv_yaml.cpp; 32 bytes).
struct OpencvYamlEntry {
  std::uint32_t key_offset = 0, key_size = 0;
  std::uint32_t value_offset = 0, value_size = 0;  // a scalar's text, a flow sequence from its '['
  std::uint32_t line = 0;
  std::uint32_t first_child = 0, next_sibling = 0;  // 0: none (entry 0 is the root, no one's child)
  OpencvYamlKind kind = OpencvYamlKind::kEmpty;
  bool flow = false;           // a flow sequence `[ … ]`; for a string: single-quoted
  std::uint16_t tag_size = 0;  // a tagged node's tag starts at value_offset
};
}  // namespace detail

// A matrix `!!opencv-matrix` with rows, cols, dt (one channel: u c w s i f d, as OpenCV writes them; a
// channel count such as "3d" is refused) and data (rows × cols values, row-major), each value as OpenCV
// holds it in its type (an `f` value rounded to float; an integer type's values integers in its range)
// and then as a double.
struct OpencvMatrix {
  int rows = 0, cols = 0;
  char type = 'd';
  std::vector<double> values;  // rows × cols, row-major
};

// One node of a document: a view, valid while the document lives. Every reading function throws
// Error(kFileRead) "FILE:LINE: key \"KEY\" …" naming what was expected.
class OpencvYamlNode {
 public:
  using Kind = OpencvYamlKind;

  Kind kind() const;
  bool is_map() const { return kind() == Kind::kMap; }
  bool is_sequence() const { return kind() == Kind::kSequence; }
  // The line the node starts on, from 1.
  int line() const;
  // "FILE:LINE" of the node, for messages.
  std::string where() const;
  // The key this node is the value of ("" for sequence items and the root).
  std::string_view key() const;
  // The tag without "!!" ("opencv-matrix"), or "".
  std::string_view tag() const;
  // A map's value for `key`, or nothing (nothing for a node that is not a map).
  std::optional<OpencvYamlNode> find(std::string_view key) const;
  // A map's values or a block sequence's items in file order; a flow sequence's items are scalars and
  // are read by strings() or matrix(), so this returns none for it.
  std::vector<OpencvYamlNode> children() const;
  // Sequence items: a block sequence's children count, a flow sequence's scalars.
  std::size_t size() const;

  // A plain scalar that is an integer (no '.', 'e' or 'E'; within int64), or nothing.
  std::optional<std::int64_t> integer() const;
  // A plain scalar that is a number, or nothing.
  std::optional<double> number() const;
  // A scalar's text, quotes removed and escapes resolved (plain numbers as written), or nothing.
  std::optional<std::string> text() const;
  // The `!!opencv-matrix` this node is; throws naming the key and what was expected.
  OpencvMatrix matrix() const;

 private:
  friend class OpencvYamlDocument;
  const detail::OpencvYamlEntry& entry() const;
  std::string_view raw() const;  // a scalar's text as written
  OpencvYamlNode(const OpencvYamlDocument* document, std::uint32_t index)
      : document_(document), index_(index) {}
  const OpencvYamlDocument* document_;
  std::uint32_t index_;
};

class OpencvYamlDocument {
 public:
  // Parses `text`; `origin` (a file name) starts every message. Throws Error(kFileRead) "ORIGIN:LINE: …".
  OpencvYamlDocument(std::string text, std::string origin);
  // The top-level map.
  OpencvYamlNode root() const { return OpencvYamlNode(this, 0); }
  const std::string& origin() const { return origin_; }

 private:
  friend class OpencvYamlNode;
  std::string text_, origin_;
  std::vector<detail::OpencvYamlEntry> nodes_;
};

// The file at `path` read whole (its size checked against PERFUSE_MAX_TEXT_BYTES first) and parsed.
OpencvYamlDocument read_opencv_yaml(const std::filesystem::path& path);

}  // namespace perfuse::capture
