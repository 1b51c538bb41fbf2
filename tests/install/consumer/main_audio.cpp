// Consumer of trav::audio: the default profile validates through the installed library.
#include <cstdio>

#include <traversable/audio_renderer.hpp>

int main() {
  const trav::AudioRenderer::Params p = trav::AudioRenderer::Params::yang2016();
  trav::AudioRenderer::Params bad = p;
  bad.sectors = 0;
  const bool ok = p.validate().empty() && !bad.validate().empty();
  std::printf("%s\n", ok ? "consumer ok" : "consumer FAILED");
  return ok ? 0 : 1;
}
