#pragma once
// Private: the guard in front of cv::FileStorage for the two YAML files a user edits by hand
// (calib.yaml, params.yaml).
//
// Why a guard and not another parser: OpenCV's YAML reader (4.6, Debian 12) is what both readers,
// their messages and their tests are built on, and yaml-cpp is not installed here. Measured on
// OpenCV 4.6 (tests/yaml_guard_test.cpp has each case) the reader fails on hostile text in four
// ways, each closed by one rule below, before the text reaches it:
//   - deep flow nesting ("a: [[[[..." x 80 000) recurses until the stack overflows
//       -> flow brackets nested at most kMaxFlowDepth, lines indented at most kMaxIndent columns;
//   - malformed flow maps ("color: { : 1 }") throw std::length_error from inside the parser
//       -> every exception is caught and reported as "<file>: malformed YAML: ...";
//   - a document whose root is indented ("   -h\n0\n\n", 9 bytes) loops forever, and so does a
//     document end marker followed by more text ("a: 1\n...-\nb: 1", found by fuzzing)
//       -> a whitelist of line forms, not a list of known hangs: outside [ ] / { } a line is blank,
//          a comment, the %YAML directive or '---' before any content, 'name: ...' or '- ...';
//          the first content line is 'name:' in column 0 (both files are maps of sections);
//          YAML's indicators (& * ! | > ? @ ` %) may not start a value; nothing our files use is
//          refused;
//   - integers are read with strtol and cast to int: 4294967936 silently becomes 640
//       -> every plain integer token must fit in int32 (0x.. hex included);
// plus the file itself: a regular file of at most kMaxYamlBytes (/dev/zero, a FIFO, a 1 GB file are
// refused before reading), and no NUL or other control bytes. libFuzzer harnesses
// (tests/fuzz/calibration_fuzz.cpp, params_fuzz.cpp) run the guarded readers in CI.

#include <string>

namespace trav::io {

/// calib.yaml and params.yaml are a few kB; 256 kB leaves room for comments and refuses anything
/// that is not a hand-written configuration.
constexpr std::size_t kMaxYamlBytes = 256 * 1024;
constexpr int kMaxFlowDepth = 8;  ///< our files nest [ ] / { } at most 2 deep
constexpr int kMaxIndent = 64;    ///< columns; bounds the block-structure recursion too

/// Reads `path` if it is a regular file of at most kMaxYamlBytes; else throws ConfigError
/// "<path>: cannot open <what> (<reason>)" / "<path>: <what> is not a regular file" / "... too
/// large".
std::string read_yaml_file(const std::string& path, const char* what);

/// Returns "" if `text` passes the rules above, else the first problem ("line 3: ...").
/// Line numbers count the text as given.
std::string yaml_guard_problem(const std::string& text);

}  // namespace trav::io
