#include "io/yaml_guard.hpp"

#include <sys/stat.h>

#include <cerrno>
#include <climits>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string_view>

#include "traversable/errors.hpp"

namespace trav::io {
namespace {

bool is_key_start(char c) { return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || c == '_'; }
bool is_key_char(char c) { return is_key_start(c) || (c >= '0' && c <= '9'); }
bool is_digit(char c) { return c >= '0' && c <= '9'; }
bool is_hex(char c) { return is_digit(c) || (c >= 'a' && c <= 'f') || (c >= 'A' && c <= 'F'); }
bool is_separator(char c) {
  return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == ',' || c == ':' || c == '[' ||
         c == ']' || c == '{' || c == '}' || c == '#';
}

bool rest_is_blank(const std::string& text, std::size_t i) {
  while (i < text.size() && (text[i] == ' ' || text[i] == '\t' || text[i] == '\r')) ++i;
  return i >= text.size() || text[i] == '\n' || text[i] == '#';
}

// "name:" followed by a space, a tab or the end of the line.
bool is_key_line(const std::string& text, std::size_t i) {
  if (i >= text.size() || !is_key_start(text[i])) return false;
  while (i < text.size() && is_key_char(text[i])) ++i;
  while (i < text.size() && (text[i] == ' ' || text[i] == '\t')) ++i;
  if (i >= text.size() || text[i] != ':') return false;
  ++i;
  return i >= text.size() || text[i] == ' ' || text[i] == '\t' || text[i] == '\r' ||
         text[i] == '\n';
}

// "-" followed by a space, a tab or the end of the line (a block sequence item).
bool is_item_line(const std::string& text, std::size_t i) {
  if (i >= text.size() || text[i] != '-') return false;
  ++i;
  return i >= text.size() || text[i] == ' ' || text[i] == '\t' || text[i] == '\r' ||
         text[i] == '\n';
}

// YAML's indicators for anchors, aliases, tags, block scalars, complex keys and reserved
// characters: none appears in our files, and each opens a part of OpenCV's reader we have no need
// to expose.
bool is_yaml_indicator(char c) {
  return c == '&' || c == '*' || c == '!' || c == '|' || c == '>' || c == '?' || c == '@' ||
         c == '`' || c == '%';
}

// A token OpenCV would read with strtol(…, 0) as an int ("640", "-3", "0x280"): checks it fits
// int32 and is not an octal number in disguise. Returns the problem or "".
std::string check_integer(std::string_view tok) {
  std::size_t i = 0;
  if (i < tok.size() && (tok[i] == '-' || tok[i] == '+')) ++i;
  if (i >= tok.size() || !is_digit(tok[i])) return {};
  const bool hex = tok.size() - i > 2 && tok[i] == '0' && (tok[i + 1] == 'x' || tok[i + 1] == 'X');
  std::size_t j = hex ? i + 2 : i;
  for (; j < tok.size(); ++j) {
    if (!(hex ? is_hex(tok[j]) : is_digit(tok[j]))) return {};  // a real number, or a word
  }
  if (!hex && tok.size() - i > 1 && tok[i] == '0') {
    return "integer '" + std::string(tok) + "' has a leading zero (OpenCV would read it as octal)";
  }
  // After the sign at most 10 characters can be in range (int32 has 10 decimal digits; "0x" and 8
  // hex digits); longer ones are out without converting.
  bool out = tok.size() - i > 10u;
  if (!out) {
    const std::string s(tok);
    errno = 0;
    const long long v = std::strtoll(s.c_str(), nullptr, 0);
    out = errno == ERANGE || v < INT_MIN || v > INT_MAX;
  }
  if (out) return "integer '" + std::string(tok) + "' is out of range [-2147483648, 2147483647]";
  return {};
}

}  // namespace

std::string read_yaml_file(const std::string& path, const char* what) {
  // stat() first: /dev/zero would be read without end and a FIFO would block the open.
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) {
    const int e = errno;
    throw ConfigError(path + ": cannot open " + what + " (" + std::strerror(e) + ")");
  }
  if (!S_ISREG(st.st_mode)) throw ConfigError(path + ": " + what + " is not a regular file");
  if (static_cast<unsigned long long>(st.st_size) > kMaxYamlBytes) {
    throw ConfigError(path + ": " + what + " is too large (" + std::to_string(st.st_size) +
                      " bytes, at most " + std::to_string(kMaxYamlBytes) + ")");
  }
  errno = 0;
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    const int e = errno;
    throw ConfigError(path + ": cannot open " + what + " (" +
                      (e != 0 ? std::strerror(e) : "unknown reason") + ")");
  }
  // Bounded read: the file may have grown (or been swapped) since the stat.
  std::string text(kMaxYamlBytes + 1, '\0');
  in.read(text.data(), static_cast<std::streamsize>(text.size()));
  if (in.bad()) throw ConfigError(path + ": cannot read " + what);
  text.resize(static_cast<std::size_t>(in.gcount()));
  if (text.size() > kMaxYamlBytes) {
    throw ConfigError(path + ": " + what + " is too large (more than " +
                      std::to_string(kMaxYamlBytes) + " bytes)");
  }
  return text;
}

std::string yaml_guard_problem(const std::string& text) {
  if (text.size() > kMaxYamlBytes) {
    return "too large (" + std::to_string(text.size()) + " bytes, at most " +
           std::to_string(kMaxYamlBytes) + ")";
  }
  int line = 1;
  int depth = 0;
  bool seen_content = false;
  std::size_t i = 0;
  const std::size_t n = text.size();
  const auto at_line = [&](const std::string& why) {
    return "line " + std::to_string(line) + ": " + why;
  };
  while (i < n) {
    // Start of a line: measure the indent, classify the line.
    std::size_t indent = 0;
    while (i + indent < n && (text[i + indent] == ' ' || text[i + indent] == '\t')) ++indent;
    const std::size_t start = i + indent;
    const char first = start < n ? text[start] : '\n';
    const bool blank = first == '\n' || first == '\r' || first == '#';
    if (!blank && depth > 0 &&
        (text.compare(start, 3, "---") == 0 || text.compare(start, 3, "...") == 0)) {
      return at_line("document markers ('---', '...') inside [ ] / { } are not allowed");
    }
    if (!blank && depth == 0) {
      if (indent > static_cast<std::size_t>(kMaxIndent)) {
        return at_line("indented more than " + std::to_string(kMaxIndent) + " columns");
      }
      // Block context: only the line forms our two files use are let through (a whitelist, not a
      // list of known hangs): the %YAML directive and one '---' before any content, 'name: ...'
      // and '- ...'. The rest of YAML (document end markers, complex keys, keys without a name)
      // is refused; OpenCV loops forever on some of it ("a: 1\n...-\nb: 1", found by fuzzing).
      const bool directive = first == '%';
      const bool marker = text.compare(start, 3, "---") == 0 && rest_is_blank(text, start + 3);
      if (directive || marker) {
        if (indent != 0 || seen_content || (directive && text.compare(start, 5, "%YAML") != 0)) {
          return at_line(directive ? "only a '%YAML' directive on the first lines is allowed"
                                   : "'---' is allowed only before the first section");
        }
      } else if (text.compare(start, 3, "...") == 0) {
        return at_line("document markers ('...') are not allowed");
      } else if (!seen_content) {
        // OpenCV loops forever on some documents whose root is not a map starting in column 0.
        if (indent != 0 || !is_key_line(text, start)) {
          return at_line("the file must be a map of sections, each 'name:' starting in column 1");
        }
      } else if (!is_key_line(text, start) && !is_item_line(text, start)) {
        return at_line("expected 'name: value' or '- item'");
      }
      seen_content = seen_content || (!directive && !marker);
      if (directive || marker) {
        while (i < n && text[i] != '\n') ++i;
        if (i < n) ++i;
        ++line;
        continue;
      }
    }
    // The rest of the line: tokens, quotes, brackets, comments.
    i = start;
    bool line_done = false;
    while (i < n && !line_done) {
      const char c = text[i];
      const unsigned char u = static_cast<unsigned char>(c);
      if ((u < 0x20 && c != '\t' && c != '\n' && c != '\r') || u == 0x7f) {
        return at_line("control character (byte " + std::to_string(u) + ") not allowed");
      }
      if (c == '\n') {
        ++i;
        line_done = true;
      } else if (c == '#' && (i == 0 || text[i - 1] == ' ' || text[i - 1] == '\t' || i == start)) {
        while (i < n && text[i] != '\n') ++i;
      } else if (c == '"' || c == '\'') {
        // Quoted scalar: skip to the closing quote on this line (OpenCV's scalars are one line).
        std::size_t k = i + 1;
        while (k < n && text[k] != c && text[k] != '\n') {
          if (c == '"' && text[k] == '\\' && k + 1 < n && text[k + 1] != '\n') ++k;
          ++k;
        }
        for (std::size_t q = i + 1; q < k && q < n; ++q) {
          const unsigned char v = static_cast<unsigned char>(text[q]);
          if ((v < 0x20 && text[q] != '\t') || v == 0x7f) {
            return at_line("control character (byte " + std::to_string(v) + ") not allowed");
          }
        }
        i = k < n && text[k] == c ? k + 1 : k;
      } else if (c == '[' || c == '{') {
        if (++depth > kMaxFlowDepth)
          return at_line("[ ] / { } nested more than " + std::to_string(kMaxFlowDepth) + " deep");
        ++i;
      } else if (c == ']' || c == '}') {
        if (depth > 0) --depth;
        ++i;
      } else if (is_separator(c)) {
        ++i;
      } else {
        std::size_t k = i;
        while (k < n && !is_separator(text[k]) && static_cast<unsigned char>(text[k]) >= 0x20 &&
               text[k] != 0x7f)
          ++k;
        if (is_yaml_indicator(c)) {
          return at_line(std::string("'") + c +
                         "' starts a YAML feature these files do not use (anchor, alias, tag, "
                         "block scalar or complex key)");
        }
        const std::string why = check_integer(std::string_view(text).substr(i, k - i));
        if (!why.empty()) return at_line(why);
        i = k;
      }
    }
    if (!line_done && i >= n) break;
    ++line;
  }
  return {};
}

}  // namespace trav::io
