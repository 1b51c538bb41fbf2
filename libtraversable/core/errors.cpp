#include "traversable/errors.hpp"

#include <atomic>
#include <sstream>

namespace trav {
namespace {

void default_handler(const char* expression, const char* file, int line, const char* message) {
  std::ostringstream os;
  os << "internal contract broken: " << expression << " at " << file << ":" << line;
  if (message != nullptr && *message != '\0') os << " (" << message << ")";
  throw std::logic_error(os.str());
}

// The assert handler is process-wide by nature (it is how a firmware image reports a broken
// contract); it is the only mutable global in the library, and is atomic.
std::atomic<AssertHandler> g_handler{&default_handler};

}  // namespace

ConfigError ConfigError::from_problems(const std::string& context,
                                       const std::vector<std::string>& problems) {
  std::ostringstream os;
  os << context << ": ";
  for (std::size_t i = 0; i < problems.size(); ++i) {
    if (i != 0) os << "; ";
    os << problems[i];
  }
  return ConfigError(os.str());
}

void throw_if_problems(const std::string& context, const std::vector<std::string>& problems) {
  if (!problems.empty()) throw ConfigError::from_problems(context, problems);
}

AssertHandler set_assert_handler(AssertHandler handler) {
  return g_handler.exchange(handler != nullptr ? handler : &default_handler);
}

void assert_failed(const char* expression, const char* file, int line, const char* message) {
  g_handler.load()(expression, file, line, message);
}

}  // namespace trav
