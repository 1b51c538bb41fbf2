#pragma once
// Test helper: a Params field's documented range, checked at its boundaries. For each bound the
// value on it (or, for an open bound, just inside) must give no problem naming the field, and the
// value just outside must give exactly the documented message "<Prefix><field> = <value>: must be
// <rule>". Floating-point fields are also refused as NaN.

#include <cmath>
#include <limits>
#include <sstream>
#include <string>
#include <type_traits>
#include <vector>

#include <gtest/gtest.h>

namespace trav::test {

template <typename T>
std::string value_text(T v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

// Problems of `problems` naming `field` ("...::field = " or "section.field = ").
inline std::vector<std::string> naming(const std::vector<std::string>& problems,
                                       const std::string& field) {
  std::vector<std::string> out;
  for (const std::string& p : problems) {
    const std::size_t at = p.find(field + " = ");
    if (at != std::string::npos && (at == 0 || p[at - 1] == ':' || p[at - 1] == '.'))
      out.push_back(p);
  }
  return out;
}

/// `validate(P) -> std::vector<std::string>`; `rule` is the documented rule text ("in [1, 10000]").
template <typename P, typename T, typename Validate>
void expect_range(const P& base, T P::*member, const std::string& field, T lo_in, T lo_out, T hi_in,
                  T hi_out, const std::string& rule, const Validate& validate) {
  SCOPED_TRACE(field);
  for (T v : {lo_in, hi_in}) {
    P p = base;
    p.*member = v;
    const auto bad = naming(validate(p), field);
    EXPECT_TRUE(bad.empty()) << field << " = " << value_text(v)
                             << " refused: " << (bad.empty() ? "" : bad.front());
  }
  for (T v : {lo_out, hi_out}) {
    P p = base;
    p.*member = v;
    const auto bad = naming(validate(p), field);
    ASSERT_EQ(bad.size(), 1u) << field << " = " << value_text(v) << " accepted";
    EXPECT_NE(bad.front().find(field + " = " + value_text(v) + ": must be " + rule),
              std::string::npos)
        << bad.front();
  }
  if constexpr (std::is_floating_point_v<T>) {
    P p = base;
    p.*member = std::numeric_limits<T>::quiet_NaN();
    EXPECT_EQ(naming(validate(p), field).size(), 1u) << field << " = nan accepted";
  }
}

template <typename P, typename T>
void expect_range(const P& base, T P::*member, const std::string& field, T lo_in, T lo_out, T hi_in,
                  T hi_out, const std::string& rule) {
  expect_range(base, member, field, lo_in, lo_out, hi_in, hi_out, rule,
               [](const P& p) { return p.validate(); });
}

/// The next representable value above / below (a value "just out" of a closed float bound).
template <typename T>
T above(T v) {
  return std::nextafter(v, std::numeric_limits<T>::infinity());
}
template <typename T>
T below(T v) {
  return std::nextafter(v, -std::numeric_limits<T>::infinity());
}

}  // namespace trav::test
