#pragma once
// Private: the one way the library words a configuration or input problem (STYLE.md, "Validate
// once, at construction, and say everything"):
//   - Params::validate() collects "<Stage>::Params::<field> = <value>: must be <rule>" with a
//     `Check` bound to the "<Stage>::Params::" prefix;
//   - a composite (Pipeline::Params) re-labels a section's problems with the key prefix a user
//     writes in params.yaml ("ransac.iterations = ...") with `append_section`;
//   - per-frame input checks throw InputError("<Stage>: <what>") through a `Require` bound to the
//     stage name; the message is a callable, built only on failure, so a good frame allocates
//     nothing;
//   - `size_str` words an image size as "<cols>x<rows>", `mat_str` adds its type.

#include <cstring>
#include <sstream>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "traversable/errors.hpp"

namespace trav::detail {

/// The value as operator<< prints it (6 significant digits for floating point).
template <typename T>
std::string str(const T& v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

/// check(problems, ok, "field", value, "in [1, 10]") appends
/// "<prefix>field = <value>: must be in [1, 10]" when !ok. NaN fails every ordered comparison, so a
/// rule written as a comparison also reports NaN.
struct Check {
  const char* prefix;
  template <typename T>
  void operator()(std::vector<std::string>& problems, bool ok, const char* field, const T& value,
                  const char* rule) const {
    if (ok) return;
    std::ostringstream os;
    os << prefix << field << " = " << value << ": must be " << rule;
    problems.push_back(os.str());
  }
};

/// lo <= v <= hi (false for NaN).
template <typename T>
constexpr bool in_range(T v, T lo, T hi) {
  return v >= lo && v <= hi;
}

/// Appends `section`'s problems to `out`, replacing the leading `from` ("GroundRansac::Params::")
/// with "<key>." ("ransac."), as the field is written in params.yaml; a message without that
/// prefix (a nested stage's, a whole-section rule) is kept whole after "<key>: ".
inline void append_section(std::vector<std::string>& out, const std::vector<std::string>& section,
                           const char* from, const char* key) {
  const std::size_t n = std::strlen(from);
  for (const std::string& s : section) {
    if (s.compare(0, n, from) == 0) {
      out.push_back(std::string(key) + "." + s.substr(n));
    } else {
      out.push_back(std::string(key) + ": " + s);
    }
  }
}

/// require(ok, [&] { return "why"; }) throws InputError("<who>: why") when !ok.
struct Require {
  const char* who;
  template <typename Message>
  void operator()(bool ok, Message&& what) const {
    if (!ok) throw InputError(std::string(who) + ": " + std::string(what()));
  }
};

inline std::string size_str(int cols, int rows) {
  return std::to_string(cols) + "x" + std::to_string(rows);
}
inline std::string size_str(const cv::Mat& m) { return size_str(m.cols, m.rows); }
/// "<cols>x<rows> <type>", e.g. "640x480 CV_8UC3".
inline std::string mat_str(const cv::Mat& m) {
  return size_str(m) + " " + cv::typeToString(m.type());
}

}  // namespace trav::detail
