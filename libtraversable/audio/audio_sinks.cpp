#include <sndfile.h>

#include <algorithm>
#include <array>
#include <cstring>
#include <limits>
#include <sstream>
#include <vector>

#include "../core/problems.hpp"
#include "openal_scope.hpp"
#include "traversable/audio_renderer.hpp"
#include "traversable/errors.hpp"

namespace trav {
namespace {

std::string str(long long v) { return std::to_string(v); }

}  // namespace

AudioSink::AudioSink(int sample_rate_hz) : sample_rate_hz_(sample_rate_hz) {}
AudioSink::~AudioSink() = default;

void AudioSink::write(const float* interleaved_stereo, std::size_t frames) {
  if (frames == 0) return;
  if (interleaved_stereo == nullptr)
    throw InputError("AudioSink::write: null buffer for " + str(static_cast<long long>(frames)) +
                     " frames");
  do_write(interleaved_stereo, frames);
}

// ---------------------------------------------------------------------------------------------
// WavFileSink

WavFileSink::WavFileSink(const std::string& path, int sample_rate_hz, Encoding encoding)
    : AudioSink(sample_rate_hz), path_(path) {
  if (sample_rate_hz < 8000 || sample_rate_hz > 192000)
    throw ConfigError("WavFileSink: sample_rate_hz = " + str(sample_rate_hz) +
                      ": must be in [8000, 192000]");
  SF_INFO info{};
  info.samplerate = sample_rate_hz;
  info.channels = 2;
  info.format =
      SF_FORMAT_WAV | (encoding == Encoding::Float32 ? SF_FORMAT_FLOAT : SF_FORMAT_PCM_16);
  SNDFILE* f = sf_open(path.c_str(), SFM_WRITE, &info);
  if (f == nullptr)
    throw InputError("WavFileSink: cannot create '" + path + "': " + sf_strerror(nullptr));
  // Keeps the RIFF sizes valid after every write (one extra seek + header write per call).
  sf_command(f, SFC_SET_UPDATE_HEADER_AUTO, nullptr, SF_TRUE);
  // 16-bit: saturate instead of wrapping around (a wrapped sample is a loud click).
  sf_command(f, SFC_SET_CLIPPING, nullptr, SF_TRUE);
  file_ = f;
}

WavFileSink::~WavFileSink() { close(); }

void WavFileSink::close() {
  if (file_ == nullptr) return;
  sf_close(static_cast<SNDFILE*>(file_));
  file_ = nullptr;
}

void WavFileSink::do_write(const float* interleaved_stereo, std::size_t frames) {
  if (file_ == nullptr) throw InputError("WavFileSink: '" + path_ + "' is closed");
  const sf_count_t n = sf_writef_float(static_cast<SNDFILE*>(file_), interleaved_stereo,
                                       static_cast<sf_count_t>(frames));
  if (n != static_cast<sf_count_t>(frames))
    throw InputError("WavFileSink: writing '" + path_ + "' failed after " +
                     str(frames_written_ + n) +
                     " frames: " + sf_strerror(static_cast<SNDFILE*>(file_)));
  frames_written_ += n;
}

std::size_t WavFileSink::do_writable_frames() const {
  return file_ == nullptr ? 0 : std::numeric_limits<std::size_t>::max();
}

// ---------------------------------------------------------------------------------------------
// DeviceSink

struct DeviceSink::Impl {
  Params params;
  ALCdevice* device = nullptr;
  ALCcontext* context = nullptr;
  ALuint source = 0;
  std::vector<ALuint> free_buffers;
  std::vector<ALuint> all_buffers;
  std::vector<float> staging;  // 2 * buffer_frames
  std::size_t staged = 0;      // frames in staging
  bool started = false;
  std::int64_t dropped = 0;
  std::int64_t underruns = 0;
  std::int64_t discarded = 0;
  std::string name;

  ~Impl() {
    if (context != nullptr) {
      {
        audio_detail::ContextScope scope(context);
        if (source != 0) {
          alSourceStop(source);
          alSourcei(source, AL_BUFFER, 0);
          alDeleteSources(1, &source);
        }
        if (!all_buffers.empty())
          alDeleteBuffers(static_cast<ALsizei>(all_buffers.size()), all_buffers.data());
      }
      alcDestroyContext(context);
    }
    if (device != nullptr) alcCloseDevice(device);
  }

  void reclaim() {
    ALint processed = 0;
    alGetSourcei(source, AL_BUFFERS_PROCESSED, &processed);
    while (processed-- > 0) {
      ALuint b = 0;
      alSourceUnqueueBuffers(source, 1, &b);
      free_buffers.push_back(b);  // capacity reserved for every buffer: no allocation
    }
  }

  void submit() {
    reclaim();
    if (free_buffers.empty()) {
      dropped +=
          static_cast<std::int64_t>(staged);  // the caller is ahead of real time: drop newest
    } else {
      const ALuint b = free_buffers.back();
      free_buffers.pop_back();
      alBufferData(b, AL_FORMAT_STEREO_FLOAT32, staging.data(),
                   static_cast<ALsizei>(staged * 2 * sizeof(float)), params.sample_rate_hz);
      alSourceQueueBuffers(source, 1, &b);
      ALint state = 0;
      alGetSourcei(source, AL_SOURCE_STATE, &state);
      if (state != AL_PLAYING) {
        if (started) ++underruns;
        alSourcePlay(source);
        started = true;
      }
    }
    staged = 0;
  }
};

std::vector<std::string> DeviceSink::Params::validate() const {
  constexpr detail::Check check{"DeviceSink::Params::"};
  std::vector<std::string> pr;
  check(pr, detail::in_range(sample_rate_hz, 8000, 192000), "sample_rate_hz", sample_rate_hz,
        "in [8000, 192000]");
  check(pr, detail::in_range(buffer_frames, 64, 16384), "buffer_frames", buffer_frames,
        "in [64, 16384]");
  check(pr, detail::in_range(buffers, 2, 16), "buffers", buffers, "in [2, 16]");
  return pr;
}

DeviceSink::DeviceSink(Params params)
    : AudioSink(params.sample_rate_hz), impl_(std::make_unique<Impl>()) {
  throw_if_problems("DeviceSink", params.validate());

  Impl& m = *impl_;
  m.params = std::move(params);
  const std::string label = m.params.device.empty()
                                ? "the default audio output device"
                                : "audio output device '" + m.params.device + "'";
  m.device = alcOpenDevice(m.params.device.empty() ? nullptr : m.params.device.c_str());
  if (m.device == nullptr)
    throw InputError(
        "DeviceSink: cannot open " + label +
        ": OpenAL found no playback device (no sound card, ALSA or PulseAudio server?)");
  const ALCchar* spec = alcGetString(m.device, ALC_DEVICE_SPECIFIER);
  m.name = spec != nullptr ? spec : "";
  // OpenAL Soft's null backend accepts audio and plays nothing; never mistake it for a device.
  if (m.name == "No Output")
    throw InputError("DeviceSink: cannot open " + label +
                     ": OpenAL offered only its null backend ('No Output')");
  // The renderer has already applied HRTF; the device must play the stereo untouched.
  std::vector<ALCint> attrs = {ALC_FREQUENCY, m.params.sample_rate_hz};
  if (alcIsExtensionPresent(m.device, "ALC_SOFT_HRTF") == ALC_TRUE)
    attrs.insert(attrs.end(), {ALC_HRTF_SOFT, ALC_FALSE});
  attrs.push_back(0);
  m.context = alcCreateContext(m.device, attrs.data());
  if (m.context == nullptr)
    throw InputError("DeviceSink: cannot create an OpenAL context on " + m.name);
  audio_detail::ContextScope scope(m.context);
  if (alIsExtensionPresent("AL_EXT_FLOAT32") != AL_TRUE ||
      alIsExtensionPresent("AL_SOFT_direct_channels") != AL_TRUE)
    throw InputError("DeviceSink: OpenAL on " + m.name +
                     " lacks AL_EXT_FLOAT32 or AL_SOFT_direct_channels");
  alGenSources(1, &m.source);
  alSourcei(m.source, AL_DIRECT_CHANNELS_SOFT, AL_TRUE);
  alSourcei(m.source, AL_SOURCE_RELATIVE, AL_TRUE);
  m.all_buffers.resize(static_cast<std::size_t>(m.params.buffers));
  alGenBuffers(m.params.buffers, m.all_buffers.data());
  m.free_buffers.reserve(m.all_buffers.size());
  m.free_buffers.assign(m.all_buffers.begin(), m.all_buffers.end());
  m.staging.assign(static_cast<std::size_t>(m.params.buffer_frames) * 2, 0.f);
  const ALenum err = alGetError();
  if (err != AL_NO_ERROR)
    throw InputError("DeviceSink: OpenAL setup on " + m.name + " failed (alGetError = " + str(err) +
                     ")");
}

DeviceSink::~DeviceSink() = default;

std::int64_t DeviceSink::dropped_frames() const { return impl_->dropped; }
std::int64_t DeviceSink::underruns() const { return impl_->underruns; }
std::int64_t DeviceSink::discarded_frames() const { return impl_->discarded; }

std::size_t DeviceSink::queued_frames() const {
  Impl& m = *impl_;
  audio_detail::ContextScope scope(m.context);
  m.reclaim();
  const std::size_t buffers = m.all_buffers.size() - m.free_buffers.size();
  ALint offset = 0;  // frames of the first queued buffer already played
  if (buffers > 0) alGetSourcei(m.source, AL_SAMPLE_OFFSET, &offset);
  const std::size_t queued = buffers * static_cast<std::size_t>(m.params.buffer_frames);
  return queued - std::min(queued, static_cast<std::size_t>(std::max(offset, 0))) + m.staged;
}

std::int64_t DeviceSink::discard_queued() {
  const auto frames = static_cast<std::int64_t>(queued_frames());
  Impl& m = *impl_;
  audio_detail::ContextScope scope(m.context);
  // A stopped source has played all it holds: detaching its buffers (AL_BUFFER 0, allowed on a
  // stopped source) hands every one back. started = false: the next submit starts playback
  // without counting an underrun.
  alSourceStop(m.source);
  alSourcei(m.source, AL_BUFFER, 0);
  m.free_buffers.assign(m.all_buffers.begin(),
                        m.all_buffers.end());  // capacity reserved: no allocation
  m.staged = 0;
  m.started = false;
  m.discarded += frames;
  return frames;
}
const std::string& DeviceSink::device_name() const { return impl_->name; }

void DeviceSink::do_write(const float* interleaved_stereo, std::size_t frames) {
  Impl& m = *impl_;
  audio_detail::ContextScope scope(m.context);
  const auto cap = static_cast<std::size_t>(m.params.buffer_frames);
  while (frames > 0) {
    const std::size_t n = std::min(frames, cap - m.staged);
    std::memcpy(m.staging.data() + 2 * m.staged, interleaved_stereo, 2 * n * sizeof(float));
    m.staged += n;
    interleaved_stereo += 2 * n;
    frames -= n;
    if (m.staged == cap) m.submit();
  }
}

std::size_t DeviceSink::do_writable_frames() const {
  Impl& m = *impl_;
  audio_detail::ContextScope scope(m.context);
  m.reclaim();
  const std::size_t room = m.free_buffers.size() * static_cast<std::size_t>(m.params.buffer_frames);
  return room > m.staged ? room - m.staged : 0;
}

}  // namespace trav
