#pragma once
// Private to trav::calibration: "field = value" for the messages of its errors and report.
#include <sstream>
#include <string>

namespace trav::calibration::detail {

template <typename T>
std::string kv(const std::string& field, const T& value) {
  std::ostringstream os;
  os << field << " = " << value;
  return os.str();
}

}  // namespace trav::calibration::detail
