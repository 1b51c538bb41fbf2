#include "traversable/audio_renderer.hpp"

#include <fluidsynth.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <opencv2/core.hpp>
#include <sstream>
#include <stdexcept>

#include "loudness.hpp"
#include "openal_scope.hpp"
#include "traversable/errors.hpp"

namespace trav {
namespace {

// FluidSynth renders in 64-frame blocks (FLUID_BUFSIZE) and applies MIDI events at block
// boundaries, so every pattern time is a multiple of it and the synth is always driven in whole
// blocks: event timing is then exact and identical from run to run.
constexpr int kQuantum = 64;
constexpr double kPi = 3.14159265358979323846;
// Blocks queued to each OpenAL source ahead of the mixer. Offline (loopback) rendering pulls
// exactly one block per step, so one block of lead would do; two keep the resampler's look-ahead
// inside queued data and never let a source run dry (a stopped source would restart with a click).
constexpr int kLeadBlocks = 2;
constexpr int kBuffersPerSource = kLeadBlocks + 2;
constexpr int kMaxSectors = 7;
constexpr int kMaxHazards = 3;
// Shared synth: groups = sectors + 1 + hazards + 1 (<= 12) tone channels plus one tick channel
// per sector: <= 19 MIDI channels, so two 16-channel ports.
constexpr int kMidiChannels = 32;
// Longest release tail rendered for a calibration note (TimGM6mb's melodic presets fall below
// -60 dB well within it; the render stops earlier when FluidSynth has no voice left).
constexpr double kCalibrationTailMs = 1500.0;

std::string str(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

int frames_for_ms(double ms, int rate) { return static_cast<int>(std::lround(ms * rate / 1000.0)); }
// Rounded to whole FluidSynth blocks, at least one block.
int quanta_for_ms(double ms, int rate) {
  const int q = static_cast<int>(std::lround(ms * rate / 1000.0 / kQuantum));
  return std::max(1, q) * kQuantum;
}

enum class Kind : std::uint8_t { Silent, OkTone, BlockedTone, Ticks, Trill, Hazard, Door };

struct Synth {
  fluid_settings_t* settings = nullptr;
  fluid_synth_t* synth = nullptr;
  int sfont_id = -1;
  int first_group = 0;  // global index of its first output group
  int groups = 0;
};

// One sector's sound, or the no-data sound.
struct Voice {
  Kind kind = Kind::Silent;
  bool restart = false;  // kind changed: release notes, start the pattern at the next block
  fluid_synth_t* synth = nullptr;
  int tone_channel = -1;
  int tick_channel = -1;
  int group = 0;  // global output group (one mono buffer per group)
  std::int64_t pattern_start = 0;
  int tone_on = -1;    // note held on tone_channel, -1 none
  int tick_on = -1;    // note held on tick_channel, -1 none
  int next_note = 60;  // note of the next tone onset
  int sector = -1;     // sector index; -1 for the no-data and hazard voices
  float level = 0.f;   // level from update()/update_hazards(), before equalisation and ducking
  float eq = 1.f;      // loudness equalisation of the note now sounding (sectors)
  float amp = 0.f, target = 0.f, step = 0.f;
  // Hazard voices.
  int hazard_id = 0;
  HazardKind hazard_kind = HazardKind::Head;
  float urgency = 0.f;                 // [0, 1]
  std::int64_t hazard_next_onset = 0;  // frame of the next ping onset
  std::int64_t hazard_onset = -1;      // frame of the last onset
  int hazard_note = 0;                 // first note of the figure now sounding
  // The door voice: the motif's notes, their count and onset spacing (frames).
  std::array<int, 3> door_notes{};
  int door_count = 0;
  int door_gap_q = 0;
  int ramp_left = 0;
  float azimuth_deg = std::numeric_limits<float>::quiet_NaN();
  ALuint source = 0;
  std::array<ALuint, kBuffersPerSource> free_buffers{};
  int free_count = 0;
};

}  // namespace

std::vector<std::string> AudioRenderer::Params::validate() const {
  std::vector<std::string> p;
  const auto bad = [&p](const std::string& field, const std::string& value, const char* rule) {
    p.push_back("AudioRenderer::Params::" + field + " = " + value + ": must be " + rule);
  };
  const auto in = [](double v, double lo, double hi) {
    return std::isfinite(v) && v >= lo && v <= hi;
  };
  if (soundfont_path.empty()) bad("soundfont_path", "''", "a readable SoundFont 2 file");
  if (hrtf != HrtfMode::Off) {
    if (sample_rate_hz != 44100 && sample_rate_hz != 48000)
      bad("sample_rate_hz", str(sample_rate_hz),
          "44100 or 48000 (the HRTF data sets' rates) unless hrtf = Off");
  } else if (sample_rate_hz < 8000 || sample_rate_hz > 192000) {
    bad("sample_rate_hz", str(sample_rate_hz), "in [8000, 192000]");
  }
  if (sectors < 1 || sectors > kMaxSectors) bad("sectors", str(sectors), "in [1, 7]");
  if (static_cast<int>(programs.size()) != sectors)
    bad("programs", "(" + str(static_cast<double>(programs.size())) + " entries)",
        "one GM program per sector");
  for (std::size_t i = 0; i < programs.size(); ++i)
    if (programs[i] < 0 || programs[i] > 127)
      bad("programs[" + str(static_cast<double>(i)) + "]", str(programs[i]), "in [0, 127]");
  if (velocity < 0 || velocity > 127) bad("velocity", str(velocity), "in [0, 127]");
  if (!in(period_ms, 100, 2000)) bad("period_ms", str(period_ms), "in [100, 2000]");
  if (!(note_ms > 0) || !(note_ms <= period_ms - 20))
    bad("note_ms", str(note_ms), "in (0, period_ms - 20]");
  if (note_min < 0 || note_min > 127) bad("note_min", str(note_min), "in [0, 127]");
  if (note_max < 0 || note_max > 127 || note_max < note_min)
    bad("note_max", str(note_max), "in [note_min, 127]");
  if (!(loudness_gamma > 0) || !(loudness_gamma <= 4))
    bad("loudness_gamma", str(loudness_gamma), "in (0, 4]");
  if (!in(gain_ramp_ms, 0, 200)) bad("gain_ramp_ms", str(gain_ramp_ms), "in [0, 200]");
  if (!in(master_gain, 0, 4)) bad("master_gain", str(master_gain), "in [0, 4]");
  if (!(azimuth_scale > 0) || !(azimuth_scale <= 3))
    bad("azimuth_scale", str(azimuth_scale), "in (0, 3]");
  if (!in(elevation_deg, -45, 45)) bad("elevation_deg", str(elevation_deg), "in [-45, 45]");
  if (!in(blocked_level, 0, 1)) bad("blocked_level", str(blocked_level), "in [0, 1]");
  if (blocked_note < 0 || blocked_note > 127) bad("blocked_note", str(blocked_note), "in [0, 127]");
  if (unknown_program < 0 || unknown_program > 127)
    bad("unknown_program", str(unknown_program), "in [0, 127]");
  if (unknown_note < 0 || unknown_note > 127) bad("unknown_note", str(unknown_note), "in [0, 127]");
  if (unknown_ticks < 1 || unknown_ticks > 4) bad("unknown_ticks", str(unknown_ticks), "in [1, 4]");
  if (!(unknown_tick_spacing_ms >= 40) ||
      !(unknown_tick_spacing_ms * static_cast<float>(std::max(unknown_ticks, 1)) <= period_ms))
    bad("unknown_tick_spacing_ms", str(unknown_tick_spacing_ms),
        "in [40, period_ms / unknown_ticks]");
  if (!in(unknown_level, 0, 1)) bad("unknown_level", str(unknown_level), "in [0, 1]");
  if (no_data_program < 0 || no_data_program > 127)
    bad("no_data_program", str(no_data_program), "in [0, 127]");
  if (no_data_note_high < 0 || no_data_note_high > 127)
    bad("no_data_note_high", str(no_data_note_high), "in [0, 127]");
  if (no_data_note_low < 0 || no_data_note_low > 127 || no_data_note_low == no_data_note_high)
    bad("no_data_note_low", str(no_data_note_low), "in [0, 127] and != no_data_note_high");
  if (no_data_pulses < 2 || no_data_pulses > 12)
    bad("no_data_pulses", str(no_data_pulses), "in [2, 12]");
  if (!in(no_data_pulse_ms, 40, 150)) {
    bad("no_data_pulse_ms", str(no_data_pulse_ms), "in [40, 150]");
  } else if (in(period_ms, 100, 2000) && no_data_pulses * no_data_pulse_ms > 2 * period_ms - 100) {
    bad("no_data_pulse_ms", str(no_data_pulse_ms),
        "such that no_data_pulses * no_data_pulse_ms <= 2 * period_ms - 100 (a silent gap)");
  }
  if (!in(no_data_level, 0, 1)) bad("no_data_level", str(no_data_level), "in [0, 1]");
  if (equalise_note_min < note_min || equalise_note_min > note_max)
    bad("equalise_note_min", str(equalise_note_min), "in [note_min, note_max]");
  if (equalise_note_max < equalise_note_min || equalise_note_max > note_max)
    bad("equalise_note_max", str(equalise_note_max), "in [equalise_note_min, note_max]");
  if (!in(equalise_target_lufs, -60, 0))
    bad("equalise_target_lufs", str(equalise_target_lufs), "in [-60, 0]");
  const HazardParams& h = hazards;
  if (!in(h.warning_m, 0.5, 10)) bad("hazards.warning_m", str(h.warning_m), "in [0.5, 10]");
  if (!in(h.body_warning_m, 0, h.warning_m))
    bad("hazards.body_warning_m", str(h.body_warning_m), "in [0, warning_m]");
  if (!in(h.near_m, 0, 0.5 * h.warning_m) || (h.body_warning_m > 0 && h.near_m >= h.body_warning_m))
    bad("hazards.near_m", str(h.near_m),
        "in [0, warning_m / 2] and < body_warning_m when that is > 0");
  if (!in(h.ping_ms, 20, 100)) bad("hazards.ping_ms", str(h.ping_ms), "in [20, 100]");
  if (!in(h.interval_far_ms, 200, 2000))
    bad("hazards.interval_far_ms", str(h.interval_far_ms), "in [200, 2000]");
  if (!in(h.interval_near_ms, 2 * h.ping_ms + 20, h.interval_far_ms))
    bad("hazards.interval_near_ms", str(h.interval_near_ms),
        "in [2 * ping_ms + 20, interval_far_ms]");
  if (!in(h.level_far, 0, 1)) bad("hazards.level_far", str(h.level_far), "in [0, 1]");
  if (!in(h.level_near, 0, 1)) bad("hazards.level_near", str(h.level_near), "in [0, 1]");
  if (!in(h.pitch_rise_semitones, 0, 12))
    bad("hazards.pitch_rise_semitones", str(h.pitch_rise_semitones), "in [0, 12]");
  if (!in(h.duck_db, 0, 40)) bad("hazards.duck_db", str(h.duck_db), "in [0, 40]");
  if (h.max_hazards < 1 || h.max_hazards > kMaxHazards)
    bad("hazards.max_hazards", str(h.max_hazards), "in [1, 3]");
  if (h.program < 0 || h.program > 127) bad("hazards.program", str(h.program), "in [0, 127]");
  for (const auto& [name, note] : {std::pair<const char*, int>{"hazards.head_note", h.head_note},
                                   {"hazards.body_note", h.body_note},
                                   {"hazards.dropoff_note", h.dropoff_note}})
    if (note < 0 || note > 108) bad(name, str(note), "in [0, 108]");
  const DoorParams& dp = door;
  if (dp.program < 0 || dp.program > 127) bad("door.program", str(dp.program), "in [0, 127]");
  if (dp.upper_note < 12 || dp.upper_note > 127)
    bad("door.upper_note", str(dp.upper_note), "in [12, 127]");
  if (dp.interval_semitones < 1 || dp.interval_semitones > 12)
    bad("door.interval_semitones", str(dp.interval_semitones), "in [1, 12]");
  if (!in(dp.note_ms, 60, dp.gap_near_ms - 50))
    bad("door.note_ms", str(dp.note_ms), "in [60, gap_near_ms - 50]");
  if (!in(dp.gap_near_ms, 150, 800)) bad("door.gap_near_ms", str(dp.gap_near_ms), "in [150, 800]");
  if (!in(dp.gap_far_ms, std::max(150.f, dp.gap_near_ms), 800))
    bad("door.gap_far_ms", str(dp.gap_far_ms), "in [gap_near_ms, 800]");
  if (!(dp.near_m >= 0) || !(dp.near_m < 10)) bad("door.near_m", str(dp.near_m), "in [0, far_m)");
  if (!(dp.far_m > dp.near_m) || !(dp.far_m <= 10))
    bad("door.far_m", str(dp.far_m), "in (near_m, 10]");
  if (!in(dp.level, 0, 1)) bad("door.level", str(dp.level), "in [0, 1]");
  if (!in(dp.duck_db, 0, 40)) bad("door.duck_db", str(dp.duck_db), "in [0, 40]");
  if (block_frames < kQuantum || block_frames > 4096 || block_frames % kQuantum != 0)
    bad("block_frames", str(block_frames), "a multiple of 64 in [64, 4096]");
  return p;
}

AudioRenderer::Params AudioRenderer::Params::for_sectors(int sectors) {
  // Seven instrument families, left to right; fewer sectors take a documented subset that keeps
  // the choir in the centre for odd counts (docs/audio.md, "Instruments").
  Params p = yang2016();
  p.sectors = sectors;
  switch (sectors) {
    case 1:
      p.programs = {52};
      break;
    case 2:
      p.programs = {71, 40};
      break;
    case 3:
      p.programs = {24, 52, 60};
      break;
    case 4:
      p.programs = {24, 71, 40, 60};
      break;
    case 5:
      p.programs = {24, 71, 52, 40, 60};
      break;
    case 6:
      p.programs = {0, 24, 71, 40, 60, 21};
      break;
    case 7:
      p.programs = {0, 24, 71, 52, 40, 60, 21};
      break;
    default:
      p.programs.clear();
      break;
  }
  return p;
}

struct AudioRenderer::Impl {
  Params params;
  int rate = 48000;
  int block = 256;
  int period_q = 0, note_q = 0, tick_spacing_q = 0, tick_len_q = 0;
  int trill_q = 0, trill_len_q = 0;  // no-data pulse spacing and length
  int ping_q = 0;                    // hazard ping length
  int door_note_q = 0;               // door motif note length
  int ramp_frames = 0;
  int n = 5;  // sectors; voices[n] = no data, voices[n + 1 ...] = hazards, then the door voice
  int hazards = 2;
  int door_voice = 8;  // n + 1 + hazards
  bool no_data = false;
  float duck = 1.f;  // amplitude factor of the sector voices (< 1 while a hazard sounds)
  // Loudness equalisation, per sector x 128 MIDI notes: amplitude factor and measured LUFS.
  std::vector<float> eq_gain;
  std::vector<float> eq_lufs;
  std::array<std::vector<float>, 2> front_ir;  // spatialiser response straight ahead, L and R

  std::vector<Synth> synths;
  std::vector<Voice> voices;  // sectors, then the no-data voice
  int groups = 0;

  // Per group: left and right of one block from FluidSynth; folded to mono per voice.
  std::vector<float> group_buffers;  // groups * 2 * block
  std::vector<float*> out_ptrs;      // groups * 2 pointers, re-aimed per quantum
  std::vector<float> mono;           // block
  std::vector<float> stereo_src;     // 2 * block, the no-data voice's direct-channel buffer
  std::vector<float> out_block;      // 2 * block, loopback output
  std::size_t out_pending = 0;       // frames of out_block not yet handed out
  std::size_t out_offset = 0;

  std::int64_t synth_clock = 0;  // frames synthesised
  std::int64_t frames_out = 0;   // frames handed out by render()

  ALCdevice* device = nullptr;
  ALCcontext* context = nullptr;
  bool hrtf = false;
  std::string hrtf_name;

  explicit Impl(Params p) : params(std::move(p)) {}
  ~Impl() { teardown(); }

  void setup();
  void setup_synths();
  void setup_openal();
  void teardown();
  void place(Voice& v, float azimuth_deg) const;
  void place_raw(ALuint source, float azimuth_deg) const;
  void capture_front_response();
  void set_target(Voice& v, float target) const;
  void run_events(Voice& v, std::int64_t t);
  void calibrate();
  void apply_level(Voice& v) const;
  void set_duck();
  void door_events(Voice& v, std::int64_t t);
  int hazard_interval_q(float urgency) const;
  void release(Voice& v) const;
  void step();
  void queue(Voice& v, const float* data, ALenum format, int bytes);
};

void AudioRenderer::Impl::setup() {
  rate = params.sample_rate_hz;
  block = params.block_frames;
  period_q = quanta_for_ms(params.period_ms, rate);
  note_q = std::min(quanta_for_ms(params.note_ms, rate), period_q - kQuantum);
  tick_spacing_q = quanta_for_ms(params.unknown_tick_spacing_ms, rate);
  // A woodblock rings ~50 ms; releasing the key after 40 ms (or before the next tick) lets it decay
  // naturally without notes piling up.
  tick_len_q = std::min(quanta_for_ms(40.0, rate), tick_spacing_q - kQuantum);
  trill_q = quanta_for_ms(params.no_data_pulse_ms, rate);
  trill_len_q = std::max(kQuantum, (trill_q / 2) / kQuantum * kQuantum);
  ping_q = quanta_for_ms(params.hazards.ping_ms, rate);
  door_note_q = quanta_for_ms(params.door.note_ms, rate);
  ramp_frames = frames_for_ms(params.gain_ramp_ms, rate);

  n = params.sectors;
  hazards = params.hazards.max_hazards;
  door_voice = n + 1 + hazards;
  groups = door_voice + 1;
  voices.resize(static_cast<std::size_t>(groups));
  // Silent until announce_door(), at its level from the start: the first motif needs no ramp.
  Voice& dv = voices[static_cast<std::size_t>(door_voice)];
  dv.level = dv.amp = dv.target = params.master_gain * params.door.level;
  group_buffers.assign(static_cast<std::size_t>(groups) * 2 * block, 0.f);
  out_ptrs.assign(static_cast<std::size_t>(groups) * 2, nullptr);
  mono.assign(static_cast<std::size_t>(block), 0.f);
  stereo_src.assign(static_cast<std::size_t>(block) * 2, 0.f);
  out_block.assign(static_cast<std::size_t>(block) * 2, 0.f);
  setup_synths();
  setup_openal();
  calibrate();
}

// The spatialiser's impulse response for a source straight ahead (HRTF or panning), captured once
// before any source plays: a temporary source gets one block of silence (so OpenAL's HRTF fade-in
// is over) then a unit impulse, and two further blocks of output are kept. The loudness
// equalisation measures each note through it, because the ear's response (the HRTF's 2-5 kHz
// concha/ear-canal gain) weighs bright and dark instruments differently by more than 1 dB.
void AudioRenderer::Impl::capture_front_response() {
  ALuint src = 0;
  ALuint bufs[3] = {0, 0, 0};
  alGenSources(1, &src);
  alGenBuffers(3, bufs);
  alSourcef(src, AL_ROLLOFF_FACTOR, 0.f);
  place_raw(src, 0.f);
  std::vector<float> x(static_cast<std::size_t>(block), 0.f);
  alBufferData(bufs[0], AL_FORMAT_MONO_FLOAT32, x.data(), static_cast<ALsizei>(x.size() * 4), rate);
  x[0] = 1.f;
  alBufferData(bufs[1], AL_FORMAT_MONO_FLOAT32, x.data(), static_cast<ALsizei>(x.size() * 4), rate);
  x[0] = 0.f;
  alBufferData(bufs[2], AL_FORMAT_MONO_FLOAT32, x.data(), static_cast<ALsizei>(x.size() * 4), rate);
  alSourceQueueBuffers(src, 3, bufs);
  alSourcePlay(src);
  std::vector<float> out(static_cast<std::size_t>(2 * block));
  alcRenderSamplesSOFT(device, out.data(), block);  // the silent block
  front_ir[0].clear();
  front_ir[1].clear();
  for (int b = 0; b < 2; ++b) {
    alcRenderSamplesSOFT(device, out.data(), block);
    for (int f = 0; f < block; ++f) {
      front_ir[0].push_back(out[static_cast<std::size_t>(2 * f)]);
      front_ir[1].push_back(out[static_cast<std::size_t>(2 * f + 1)]);
    }
  }
  alSourceStop(src);
  alSourcei(src, AL_BUFFER, 0);
  alDeleteSources(1, &src);
  alDeleteBuffers(3, bufs);
  // Trim to the taps that matter (below 1e-5 of the peak on both sides), keeping the onset.
  std::size_t first = front_ir[0].size(), last = 0;
  float peak = 0.f;
  for (const auto& h : front_ir)
    for (float c : h) peak = std::max(peak, std::abs(c));
  for (const auto& h : front_ir)
    for (std::size_t t = 0; t < h.size(); ++t)
      if (std::abs(h[t]) > 1e-5f * peak) {
        first = std::min(first, t);
        last = std::max(last, t);
      }
  if (!(peak > 0.f)) {
    throw InputError("AudioRenderer: the spatialiser renders an impulse as silence");
  }
  for (auto& h : front_ir) h = std::vector<float>(h.begin() + first, h.begin() + last + 1);
}

void AudioRenderer::Impl::setup_synths() {
  {
    std::ifstream probe(params.soundfont_path, std::ios::binary);
    if (!probe || !fluid_is_soundfont(params.soundfont_path.c_str()))
      throw InputError("AudioRenderer: sound font '" + params.soundfont_path +
                       "' is missing, unreadable or not a SoundFont 2 file");
  }
  const bool shared = params.synth_layout == SynthLayout::SharedSynth;
  const int count = shared ? 1 : groups;
  synths.resize(static_cast<std::size_t>(count));
  for (int s = 0; s < count; ++s) {
    Synth& sy = synths[static_cast<std::size_t>(s)];
    sy.groups = shared ? groups : 1;
    sy.first_group = shared ? 0 : s;
    sy.settings = new_fluid_settings();
    if (sy.settings == nullptr)
      throw InputError("AudioRenderer: FluidSynth could not create its settings");
    fluid_settings_setnum(sy.settings, "synth.sample-rate", rate);
    fluid_settings_setint(sy.settings, "synth.audio-channels", sy.groups);
    fluid_settings_setint(sy.settings, "synth.audio-groups", sy.groups);
    fluid_settings_setint(sy.settings, "synth.midi-channels", kMidiChannels);
    // Dry instruments: reverb and chorus would smear the onsets that carry direction, and the
    // spatialiser must receive each instrument alone.
    fluid_settings_setint(sy.settings, "synth.reverb.active", 0);
    fluid_settings_setint(sy.settings, "synth.chorus.active", 0);
    // Unit gain: levels are set by our own amplitude curve (FluidSynth's default is 0.2).
    fluid_settings_setnum(sy.settings, "synth.gain", 1.0);
    // The caller serialises update()/render(); no FluidSynth mutex, no worker threads, no mlock
    // (mlock of several copies of the sound font fails under the default RLIMIT_MEMLOCK).
    fluid_settings_setint(sy.settings, "synth.threadsafe-api", 0);
    fluid_settings_setint(sy.settings, "synth.cpu-cores", 1);
    fluid_settings_setint(sy.settings, "synth.lock-memory", 0);
    sy.synth = new_fluid_synth(sy.settings);
    if (sy.synth == nullptr)
      throw InputError("AudioRenderer: FluidSynth could not create a synthesiser");
    sy.sfont_id = fluid_synth_sfload(sy.synth, params.soundfont_path.c_str(), 1);
    if (sy.sfont_id == FLUID_FAILED)
      throw InputError("AudioRenderer: FluidSynth could not load '" + params.soundfont_path + "'");
  }

  std::vector<std::string> problems;
  const auto select = [&](const Synth& sy, int channel, int program, const std::string& field) {
    // FluidSynth makes MIDI channel 10 a drum channel by default; every channel here is melodic.
    fluid_synth_set_channel_type(sy.synth, channel, CHANNEL_TYPE_MELODIC);
    if (fluid_synth_program_select(sy.synth, channel, sy.sfont_id, 0, program) != FLUID_OK)
      problems.push_back("AudioRenderer::Params::" + field + " = " + str(program) +
                         ": must be a program of bank 0 in '" + params.soundfont_path + "'");
  };
  for (int i = 0; i < groups; ++i) {
    Voice& v = voices[static_cast<std::size_t>(i)];
    const Synth& sy = synths[shared ? 0 : static_cast<std::size_t>(i)];
    v.synth = sy.synth;
    v.group = i;
    v.sector = i < n ? i : -1;
    if (i < n) {
      // Shared synth: MIDI channel c plays into group c % groups, so sector i's tone channel i and
      // tick channel groups + i both land in group i.
      v.tone_channel = shared ? i : 0;
      v.tick_channel = shared ? groups + i : 1;
      select(sy, v.tone_channel, params.programs[static_cast<std::size_t>(i)],
             "programs[" + str(i) + "]");
      select(sy, v.tick_channel, params.unknown_program, "unknown_program");
    } else {
      v.tone_channel = shared ? i : 0;
      if (i == door_voice)
        select(sy, v.tone_channel, params.door.program, "door.program");
      else
        select(sy, v.tone_channel, i == n ? params.no_data_program : params.hazards.program,
               i == n ? "no_data_program" : "hazards.program");
    }
  }
  throw_if_problems("AudioRenderer", problems);
}

// Loudness equalisation, computed at construction (docs/audio.md, "Loudness"): every calibrated
// note of every sector's instrument is rendered once, alone, through the synth the renderer plays
// it on -- on for note_ms at the renderer's velocity, then released until FluidSynth has no voice
// left -- and folded modulo one period: that is the steady-state signal of the repeating pattern
// (voices add, and a note's tail overlaps the next notes coherently, which a sum of energies would
// miss by up to 1 dB). Its K-weighted mean square (the filter run over the periodic signal twice,
// the second pass measured) gives the note's loudness. Done here rather than as a stored table so
// that it follows any sound font, program, velocity, note length and sample rate; it costs one
// offline render of (note_ms + release) per note (bench: BM_Construct).
void AudioRenderer::Impl::calibrate() {
  eq_gain.assign(static_cast<std::size_t>(n) * 128, 1.f);
  eq_lufs.assign(static_cast<std::size_t>(n) * 128, std::numeric_limits<float>::quiet_NaN());
  if (!params.equalise_loudness) return;
  const int lo = params.equalise_note_min, hi = params.equalise_note_max;
  const int tail_q = quanta_for_ms(kCalibrationTailMs, rate);
  std::vector<float*> ptrs(out_ptrs.size());
  std::vector<float> folded(static_cast<std::size_t>(period_q));
  // Power weight per DFT bin of one period: (|H_left|^2 + |H_right|^2) |K|^2.
  std::vector<double> weight(static_cast<std::size_t>(period_q), 0.0);
  {
    const audio_detail::KWeighting k(rate);
    cv::Mat ir_spectrum;
    for (const auto& h : front_ir) {
      std::vector<float> padded(static_cast<std::size_t>(period_q), 0.f);
      std::copy_n(h.begin(), std::min<std::size_t>(h.size(), padded.size()), padded.begin());
      cv::dft(cv::Mat(1, period_q, CV_32F, padded.data()), ir_spectrum, cv::DFT_COMPLEX_OUTPUT);
      for (int b = 0; b < period_q; ++b) {
        const cv::Vec2f c = ir_spectrum.at<cv::Vec2f>(0, b);
        weight[static_cast<std::size_t>(b)] += double(c[0]) * c[0] + double(c[1]) * c[1];
      }
    }
    for (int b = 0; b < period_q; ++b)
      weight[static_cast<std::size_t>(b)] *= k.power_response(2.0 * kPi * b / period_q);
  }
  cv::Mat spectrum;
  for (int i = 0; i < n; ++i) {
    Voice& v = voices[static_cast<std::size_t>(i)];
    const Synth* sy = nullptr;
    for (const Synth& s : synths)
      if (s.synth == v.synth) sy = &s;
    const std::size_t gb = static_cast<std::size_t>(2 * v.group) * block;
    for (int note = lo; note <= hi; ++note) {
      std::fill(folded.begin(), folded.end(), 0.f);
      fluid_synth_noteon(v.synth, v.tone_channel, note, params.velocity);
      for (int t = 0; t < note_q + tail_q; t += kQuantum) {
        if (t == note_q) fluid_synth_noteoff(v.synth, v.tone_channel, note);
        if (t > note_q && fluid_synth_get_active_voice_count(v.synth) == 0) break;
        for (int g = 0; g < sy->groups; ++g) {
          float* left =
              group_buffers.data() + static_cast<std::size_t>(2 * (sy->first_group + g)) * block;
          std::fill(left, left + kQuantum, 0.f);
          std::fill(left + block, left + block + kQuantum, 0.f);
          ptrs[static_cast<std::size_t>(2 * g)] = left;
          ptrs[static_cast<std::size_t>(2 * g + 1)] = left + block;
        }
        fluid_synth_process(v.synth, kQuantum, 0, nullptr, 2 * sy->groups, ptrs.data());
        // period_q is a multiple of kQuantum, so a quantum never straddles the fold.
        float* dst = folded.data() + t % period_q;
        for (std::size_t f = 0; f < static_cast<std::size_t>(kQuantum); ++f)
          dst[f] += group_buffers[gb + f] + group_buffers[gb + block + f];
      }
      fluid_synth_all_sounds_off(v.synth, v.tone_channel);
      // Through the spatialiser and the K-weighting, per ear, summed (BS.1770 channel weights 1):
      // the signal is periodic, so both are products at the DFT bins of one period (Parseval).
      cv::dft(cv::Mat(1, period_q, CV_32F, folded.data()), spectrum, cv::DFT_COMPLEX_OUTPUT);
      double acc = 0;
      for (int b = 0; b < period_q; ++b) {
        const cv::Vec2f c = spectrum.at<cv::Vec2f>(0, b);
        acc += (double(c[0]) * c[0] + double(c[1]) * c[1]) * weight[static_cast<std::size_t>(b)];
      }
      const double ms = acc / (double(period_q) * period_q);
      const std::size_t at = static_cast<std::size_t>(i) * 128 + static_cast<std::size_t>(note);
      if (!(ms > 0))
        throw ConfigError("AudioRenderer::Params::programs[" + str(i) +
                          "] = " + str(params.programs[static_cast<std::size_t>(i)]) +
                          ": renders silence at MIDI note " + str(note) + " in '" +
                          params.soundfont_path + "' (cannot equalise its loudness)");
      const double lufs = audio_detail::lufs_from_mean_square(ms);
      eq_lufs[at] = static_cast<float>(lufs);
      eq_gain[at] = static_cast<float>(std::pow(10.0, (params.equalise_target_lufs - lufs) / 20.0));
    }
    // Notes outside the calibrated range take the nearest calibrated note's gain.
    const std::size_t row = static_cast<std::size_t>(i) * 128;
    for (int note = 0; note < lo; ++note) eq_gain[row + note] = eq_gain[row + lo];
    for (int note = hi + 1; note < 128; ++note) eq_gain[row + note] = eq_gain[row + hi];
  }
  std::fill(group_buffers.begin(), group_buffers.end(), 0.f);
}

void AudioRenderer::Impl::setup_openal() {
  using audio_detail::ContextScope;
  if (alcIsExtensionPresent(nullptr, "ALC_SOFT_loopback") != ALC_TRUE ||
      alcIsExtensionPresent(nullptr, "ALC_EXT_thread_local_context") != ALC_TRUE)
    throw InputError(
        "AudioRenderer: OpenAL lacks ALC_SOFT_loopback or ALC_EXT_thread_local_context "
        "(OpenAL Soft >= 1.19 is required)");
  device = alcLoopbackOpenDeviceSOFT(nullptr);
  if (device == nullptr) throw InputError("AudioRenderer: OpenAL could not open a loopback device");
  if (alcIsRenderFormatSupportedSOFT(device, rate, ALC_STEREO_SOFT, ALC_FLOAT_SOFT) != ALC_TRUE)
    throw InputError("AudioRenderer: OpenAL loopback cannot render float stereo at " + str(rate) +
                     " Hz");
  const bool want_hrtf = params.hrtf != HrtfMode::Off;
  const bool has_hrtf_ext = alcIsExtensionPresent(device, "ALC_SOFT_HRTF") == ALC_TRUE;
  std::vector<ALCint> attrs = {ALC_FORMAT_CHANNELS_SOFT, ALC_STEREO_SOFT, ALC_FORMAT_TYPE_SOFT,
                               ALC_FLOAT_SOFT,           ALC_FREQUENCY,   rate};
  if (has_hrtf_ext) attrs.insert(attrs.end(), {ALC_HRTF_SOFT, want_hrtf ? ALC_TRUE : ALC_FALSE});
  // The limiter would compress loud scenes and break "amplitude = gain" (we render float,
  // unclipped).
  if (alcIsExtensionPresent(device, "ALC_SOFT_output_limiter") == ALC_TRUE)
    attrs.insert(attrs.end(), {ALC_OUTPUT_LIMITER_SOFT, ALC_FALSE});
  attrs.push_back(0);
  context = alcCreateContext(device, attrs.data());
  if (context == nullptr)
    throw InputError("AudioRenderer: OpenAL could not create a loopback context");

  ContextScope scope(context);
  ALCint enabled = ALC_FALSE;
  if (has_hrtf_ext) alcGetIntegerv(device, ALC_HRTF_SOFT, 1, &enabled);
  hrtf = enabled == ALC_TRUE;
  if (hrtf) {
    const ALCchar* name = alcGetString(device, ALC_HRTF_SPECIFIER_SOFT);
    hrtf_name = name != nullptr ? name : "";
  }
  if (params.hrtf == HrtfMode::Require && !hrtf) {
    ALCint status = 0;
    if (has_hrtf_ext) alcGetIntegerv(device, ALC_HRTF_STATUS_SOFT, 1, &status);
    throw InputError(
        "AudioRenderer: hrtf = Require but OpenAL could not enable HRTF on the loopback device "
        "(ALC_SOFT_HRTF " +
        std::string(has_hrtf_ext ? "present" : "absent") +
        ", ALC_HRTF_STATUS_SOFT = " + str(status) + ")");
  }
  if (alIsExtensionPresent("AL_EXT_FLOAT32") != AL_TRUE ||
      alIsExtensionPresent("AL_SOFT_direct_channels") != AL_TRUE)
    throw InputError("AudioRenderer: OpenAL lacks AL_EXT_FLOAT32 or AL_SOFT_direct_channels");
  // Distance is not a cue here: loudness is reserved for path length, so no attenuation.
  alDistanceModel(AL_NONE);
  capture_front_response();

  std::vector<ALuint> sources(voices.size());
  for (std::size_t i = 0; i < voices.size(); ++i) {
    Voice& v = voices[i];
    alGenSources(1, &v.source);
    alGenBuffers(kBuffersPerSource, v.free_buffers.data());
    v.free_count = kBuffersPerSource;
    alSourcef(v.source, AL_ROLLOFF_FACTOR, 0.f);
    const bool no_data_voice = static_cast<int>(i) == n;
    if (no_data_voice) {
      // Identical in both ears, bypassing the spatialiser: "inside the head", unlike any direction.
      alSourcei(v.source, AL_DIRECT_CHANNELS_SOFT, AL_TRUE);
      alSourcei(v.source, AL_SOURCE_RELATIVE, AL_TRUE);
      alSource3f(v.source, AL_POSITION, 0.f, 0.f, 0.f);
    } else if (static_cast<int>(i) < n) {
      // Until the first update() a sector sits at its nominal position across a 60 deg field.
      const float az = params.sectors == 1 ? 0.f
                                           : -30.f + 60.f * static_cast<float>(i) /
                                                         static_cast<float>(params.sectors - 1);
      place(v, az);
    } else {
      place(v, 0.f);  // a hazard voice is placed at its obstacle's bearing when it starts
    }
    // Prime the queue with silence so the mixer always has kLeadBlocks blocks ahead.
    std::fill(mono.begin(), mono.end(), 0.f);
    std::fill(stereo_src.begin(), stereo_src.end(), 0.f);
    for (int b = 0; b < kLeadBlocks; ++b) {
      if (no_data_voice)
        queue(v, stereo_src.data(), AL_FORMAT_STEREO_FLOAT32,
              static_cast<int>(stereo_src.size() * sizeof(float)));
      else
        queue(v, mono.data(), AL_FORMAT_MONO_FLOAT32,
              static_cast<int>(mono.size() * sizeof(float)));
    }
    sources[i] = v.source;
  }
  alSourcePlayv(static_cast<ALsizei>(sources.size()), sources.data());
  const ALenum err = alGetError();
  if (err != AL_NO_ERROR)
    throw InputError("AudioRenderer: OpenAL setup failed (alGetError = " + str(err) + ")");
}

void AudioRenderer::Impl::teardown() {
  if (context != nullptr) {
    {
      audio_detail::ContextScope scope(context);
      for (Voice& v : voices) {
        if (v.source == 0) continue;
        alSourceStop(v.source);
        alSourcei(v.source, AL_BUFFER, 0);
        alDeleteSources(1, &v.source);
        alDeleteBuffers(kBuffersPerSource, v.free_buffers.data());
        v.source = 0;
      }
    }
    alcDestroyContext(context);
    context = nullptr;
  }
  if (device != nullptr) {
    alcCloseDevice(device);
    device = nullptr;
  }
  for (Synth& s : synths) {
    if (s.synth != nullptr) delete_fluid_synth(s.synth);
    if (s.settings != nullptr) delete_fluid_settings(s.settings);
    s.synth = nullptr;
    s.settings = nullptr;
  }
}

// OpenAL: listener at the origin facing -z, +x right, +y up. Cue azimuth is positive to the right.
void AudioRenderer::Impl::place(Voice& v, float azimuth_deg) const {
  if (azimuth_deg == v.azimuth_deg) return;
  v.azimuth_deg = azimuth_deg;
  place_raw(v.source, azimuth_deg);
}

void AudioRenderer::Impl::place_raw(ALuint source, float azimuth_deg) const {
  constexpr double kDeg = 3.14159265358979323846 / 180.0;
  const double a = params.azimuth_scale * azimuth_deg * kDeg;
  const double e = params.elevation_deg * kDeg;
  alSource3f(source, AL_POSITION, static_cast<float>(std::sin(a) * std::cos(e)),
             static_cast<float>(std::sin(e)), static_cast<float>(-std::cos(a) * std::cos(e)));
}

// Level of a voice from now on: its update() level, times the equalisation of the note sounding and
// the hazard duck for sector voices.
void AudioRenderer::Impl::apply_level(Voice& v) const {
  set_target(v, v.sector >= 0 ? v.level * v.eq * duck : v.level);
}

void AudioRenderer::Impl::set_duck() {
  bool any = false;
  for (int h = 0; h < hazards; ++h)
    any = any || voices[static_cast<std::size_t>(n + 1 + h)].kind == Kind::Hazard;
  const bool door = voices[static_cast<std::size_t>(door_voice)].kind == Kind::Door;
  const double duck_db = std::max(any ? double(params.hazards.duck_db) : 0.0,
                                  door ? double(params.door.duck_db) : 0.0);
  const float d = duck_db > 0.0 ? static_cast<float>(std::pow(10.0, -duck_db / 20.0)) : 1.f;
  if (d == duck) return;
  duck = d;
  for (int i = 0; i < n; ++i) apply_level(voices[static_cast<std::size_t>(i)]);
}

int AudioRenderer::Impl::hazard_interval_q(float urgency) const {
  const HazardParams& h = params.hazards;
  const double ms = h.interval_far_ms + (h.interval_near_ms - h.interval_far_ms) * urgency;
  return quanta_for_ms(ms, rate);
}

void AudioRenderer::Impl::set_target(Voice& v, float target) const {
  if (target == v.target) return;
  v.target = target;
  if (ramp_frames == 0) {
    v.amp = target;
    v.ramp_left = 0;
    return;
  }
  // Linear ramp from wherever the level is now: continuous even when a ramp is interrupted.
  v.step = (target - v.amp) / static_cast<float>(ramp_frames);
  v.ramp_left = ramp_frames;
}

void AudioRenderer::Impl::release(Voice& v) const {
  if (v.tone_on >= 0) fluid_synth_noteoff(v.synth, v.tone_channel, v.tone_on);
  if (v.tick_on >= 0) fluid_synth_noteoff(v.synth, v.tick_channel, v.tick_on);
  v.tone_on = v.tick_on = -1;
}

// Fires the pattern events due at frame t (a multiple of kQuantum).
void AudioRenderer::Impl::run_events(Voice& v, std::int64_t t) {
  if (v.restart) {
    release(v);
    // A new sound starting while the level still falls towards it would sound at the old, higher
    // level (e.g. the first Unknown tick at the Ok tone's level: a click); it starts once the
    // ramp is done. A rising level starts at once (the ramp only softens its attack).
    const bool falling = v.ramp_left > 0 && v.target < v.amp;
    const int wait = falling ? (v.ramp_left + kQuantum - 1) / kQuantum * kQuantum : 0;
    v.pattern_start = t + wait;
    v.hazard_next_onset = v.pattern_start;
    v.hazard_onset = -1;
    v.restart = false;
  }
  if (t < v.pattern_start) return;
  const auto phase = static_cast<int>((t - v.pattern_start) % period_q);
  const auto tone_on = [&](int note, int vel) {
    if (v.tone_on >= 0) fluid_synth_noteoff(v.synth, v.tone_channel, v.tone_on);
    fluid_synth_noteon(v.synth, v.tone_channel, note, vel);
    v.tone_on = note;
  };
  const auto tone_off = [&] {
    if (v.tone_on >= 0) fluid_synth_noteoff(v.synth, v.tone_channel, v.tone_on);
    v.tone_on = -1;
  };
  switch (v.kind) {
    case Kind::Silent:
      break;
    case Kind::OkTone:
    case Kind::BlockedTone:
      if (phase == 0) {
        tone_on(v.next_note, params.velocity);
        // The new note's loudness equalisation starts with it (through the level ramp).
        const float eq = v.kind == Kind::OkTone ? eq_gain[static_cast<std::size_t>(v.sector) * 128 +
                                                          static_cast<std::size_t>(v.next_note)]
                                                : 1.f;
        if (eq != v.eq) {
          v.eq = eq;
          apply_level(v);
        }
      } else if (phase == note_q) {
        tone_off();
      }
      break;
    case Kind::Ticks:
      for (int k = 0; k < params.unknown_ticks; ++k) {
        if (phase == k * tick_spacing_q) {
          if (v.tick_on >= 0) fluid_synth_noteoff(v.synth, v.tick_channel, v.tick_on);
          fluid_synth_noteon(v.synth, v.tick_channel, params.unknown_note, 127);
          v.tick_on = params.unknown_note;
        } else if (phase == k * tick_spacing_q + tick_len_q && v.tick_on >= 0) {
          fluid_synth_noteoff(v.synth, v.tick_channel, v.tick_on);
          v.tick_on = -1;
        }
      }
      break;
    case Kind::Trill: {
      // A burst of no_data_pulses pulses alternating high/low every trill_q, then silence until
      // the next burst, every 2 periods.
      const auto burst = static_cast<int>((t - v.pattern_start) % (2 * period_q));
      const int k = burst / trill_q, within = burst % trill_q;
      if (k < params.no_data_pulses) {
        if (within == 0)
          tone_on(k % 2 == 0 ? params.no_data_note_high : params.no_data_note_low, params.velocity);
        else if (within == trill_len_q)
          tone_off();
      }
      break;
    }
    case Kind::Door:
      door_events(v, t);
      break;
    case Kind::Hazard: {
      const HazardParams& h = params.hazards;
      if (t >= v.hazard_next_onset) {
        const int rise = static_cast<int>(std::lround(h.pitch_rise_semitones * v.urgency));
        v.hazard_note = (v.hazard_kind == HazardKind::Head   ? h.head_note
                         : v.hazard_kind == HazardKind::Body ? h.body_note
                                                             : h.dropoff_note + 7) +
                        rise;
        tone_on(v.hazard_note, 127);
        v.hazard_onset = t;
        // The interval follows the distance at every onset: the rate changes without a restart.
        v.hazard_next_onset = t + hazard_interval_q(v.urgency);
      } else if (v.hazard_onset >= 0) {
        const std::int64_t since = t - v.hazard_onset;
        if (since == ping_q) {
          if (v.hazard_kind == HazardKind::Dropoff)
            tone_on(v.hazard_note - 7, 127);  // the falling second note of the drop-off figure
          else
            tone_off();
        } else if (since == 2 * ping_q && v.hazard_kind == HazardKind::Dropoff) {
          tone_off();
        }
      }
      break;
    }
  }
}

// The door motif: door_count notes door_gap_q apart from pattern_start, each held door_note_q (or
// until the next onset); after the last one's release the voice is silent again (its ring decays
// by itself) and the cues come back up.
void AudioRenderer::Impl::door_events(Voice& v, std::int64_t t) {
  const std::int64_t since = t - v.pattern_start;
  const std::int64_t gap = v.door_gap_q, held = door_note_q;
  const auto off = [&] {
    if (v.tone_on >= 0) fluid_synth_noteoff(v.synth, v.tone_channel, v.tone_on);
    v.tone_on = -1;
  };
  for (int k = 0; k < v.door_count; ++k) {
    const std::int64_t on = k * gap;
    if (since == on) {
      off();  // a note held to the next onset is released by it
      const int note = v.door_notes[static_cast<std::size_t>(k)];
      fluid_synth_noteon(v.synth, v.tone_channel, note, 127);
      v.tone_on = note;
    } else if (since == on + held && (held < gap || k + 1 == v.door_count)) {
      off();
      if (k + 1 == v.door_count) {
        v.kind = Kind::Silent;
        set_duck();
      }
    }
  }
}

void AudioRenderer::Impl::queue(Voice& v, const float* data, ALenum format, int bytes) {
  ALint processed = 0;
  alGetSourcei(v.source, AL_BUFFERS_PROCESSED, &processed);
  while (processed-- > 0 && v.free_count < kBuffersPerSource) {
    alSourceUnqueueBuffers(v.source, 1, &v.free_buffers[static_cast<std::size_t>(v.free_count)]);
    ++v.free_count;
  }
  TRAV_ASSERT(v.free_count > 0, "AudioRenderer: an OpenAL source has no free buffer");
  if (v.free_count == 0) return;
  const ALuint buffer = v.free_buffers[static_cast<std::size_t>(--v.free_count)];
  alBufferData(buffer, format, data, bytes, rate);
  alSourceQueueBuffers(v.source, 1, &buffer);
}

void AudioRenderer::Impl::step() {
  std::fill(group_buffers.begin(), group_buffers.end(), 0.f);
  for (int q = 0; q < block; q += kQuantum) {
    for (Voice& v : voices) run_events(v, synth_clock);
    for (int g = 0; g < groups; ++g) {
      float* left = group_buffers.data() + static_cast<std::size_t>(2 * g) * block;
      out_ptrs[static_cast<std::size_t>(2 * g)] = left + q;
      out_ptrs[static_cast<std::size_t>(2 * g + 1)] = left + block + q;
    }
    // fluid_synth_process mixes (adds) into the buffers, hence the zeroing above.
    for (const Synth& s : synths)
      fluid_synth_process(s.synth, kQuantum, 0, nullptr, 2 * s.groups,
                          out_ptrs.data() + static_cast<std::size_t>(2 * s.first_group));
    synth_clock += kQuantum;
  }
  for (std::size_t i = 0; i < voices.size(); ++i) {
    Voice& v = voices[i];
    const float* left = group_buffers.data() + static_cast<std::size_t>(2 * v.group) * block;
    const float* right = left + block;
    // Fold to mono as L + R: a preset's own pan or stereo samples keep their full level.
    for (int k = 0; k < block; ++k) {
      if (v.ramp_left > 0) {
        v.amp += v.step;
        if (--v.ramp_left == 0) v.amp = v.target;
      }
      mono[static_cast<std::size_t>(k)] = (left[k] + right[k]) * v.amp;
    }
    if (static_cast<int>(i) == n) {
      for (int k = 0; k < block; ++k)
        stereo_src[static_cast<std::size_t>(2 * k)] =
            stereo_src[static_cast<std::size_t>(2 * k + 1)] = mono[static_cast<std::size_t>(k)];
      queue(v, stereo_src.data(), AL_FORMAT_STEREO_FLOAT32,
            static_cast<int>(stereo_src.size() * sizeof(float)));
    } else {
      queue(v, mono.data(), AL_FORMAT_MONO_FLOAT32, static_cast<int>(mono.size() * sizeof(float)));
    }
  }
  alcRenderSamplesSOFT(device, out_block.data(), block);
  out_pending = static_cast<std::size_t>(block);
  out_offset = 0;
}

AudioRenderer::AudioRenderer(Params params) {
  throw_if_problems("AudioRenderer", params.validate());
  impl_ = std::make_unique<Impl>(std::move(params));
  impl_->setup();
}

AudioRenderer::~AudioRenderer() = default;
AudioRenderer::AudioRenderer(AudioRenderer&&) noexcept = default;
AudioRenderer& AudioRenderer::operator=(AudioRenderer&&) noexcept = default;

const AudioRenderer::Params& AudioRenderer::params() const { return impl_->params; }
int AudioRenderer::sample_rate_hz() const { return impl_->rate; }
bool AudioRenderer::hrtf_enabled() const { return impl_->hrtf; }
const std::string& AudioRenderer::hrtf_name() const { return impl_->hrtf_name; }
std::int64_t AudioRenderer::frames_rendered() const { return impl_->frames_out; }
std::size_t AudioRenderer::latency_frames() const {
  return static_cast<std::size_t>(kLeadBlocks * impl_->block) + impl_->out_pending;
}

void AudioRenderer::update(const std::vector<Cue>& cues, bool no_data) {
  Impl& m = *impl_;
  const Params& p = m.params;
  audio_detail::ContextScope scope(m.context);
  if (!no_data) {
    // Checked before anything changes, so a bad cue leaves the previous sounds playing.
    if (static_cast<int>(cues.size()) != p.sectors)
      throw InputError("AudioRenderer::update: " + str(static_cast<double>(cues.size())) +
                       " cues, expected " + str(p.sectors) + " (Params::sectors)");
    for (std::size_t i = 0; i < cues.size(); ++i) {
      const Cue& c = cues[i];
      // Gain and pitch matter (and are checked) only for Ok cues.
      const bool ok = c.state == CueState::Ok;
      if (!std::isfinite(c.azimuth_deg) || std::abs(c.azimuth_deg * p.azimuth_scale) > 90.f ||
          (ok && !(c.gain >= 0.f && c.gain <= 1.f)) ||
          (ok && !(c.pitch_hz > 0.f && std::isfinite(c.pitch_hz))))
        throw InputError(
            "AudioRenderer::update: cue " + str(static_cast<double>(i)) + " (azimuth " +
            str(c.azimuth_deg) + " deg, gain " + str(c.gain) + ", pitch " + str(c.pitch_hz) +
            " Hz): azimuth * azimuth_scale must be within +-90 deg; an Ok cue needs gain in "
            "[0, 1] and pitch_hz > 0");
    }
  }
  m.no_data = no_data;
  Voice& nd = m.voices[static_cast<std::size_t>(m.n)];
  const Kind nd_kind = no_data ? Kind::Trill : Kind::Silent;
  if (nd_kind != nd.kind) {
    nd.kind = nd_kind;
    nd.restart = true;
  }
  nd.level = no_data ? p.master_gain * p.no_data_level : 0.f;
  m.apply_level(nd);
  if (no_data) {
    // Stale sensors: whatever the cues and obstacles say is void, so they are not even looked at -
    // a garbage cue must never keep the no-data sound from playing.
    for (std::size_t i = 0; i < m.voices.size(); ++i) {
      if (static_cast<int>(i) == m.n) continue;
      Voice& v = m.voices[i];
      if (v.kind != Kind::Silent) {
        v.kind = Kind::Silent;
        v.restart = true;
      }
      v.hazard_id = 0;
      v.level = 0.f;
      m.apply_level(v);
    }
    m.set_duck();
    return;
  }
  const Kind blocked_kind = p.blocked_level > 0.f ? Kind::BlockedTone : Kind::Silent;
  for (std::size_t i = 0; i < cues.size(); ++i) {
    const Cue& c = cues[i];
    Voice& v = m.voices[i];
    m.place(v, c.azimuth_deg);
    Kind kind = Kind::Silent;
    float level = 0.f;
    if (c.state == CueState::Unknown) {
      kind = Kind::Ticks;
      level = p.master_gain * p.unknown_level;
    } else if (c.state == CueState::Ok && c.gain > 0.f) {
      kind = Kind::OkTone;
      level = p.master_gain * std::pow(c.gain, p.loudness_gamma);
      // Nearest equal-tempered MIDI note: note = 69 + 12 log2(f / 440 Hz).
      const double note = 69.0 + 12.0 * std::log2(static_cast<double>(c.pitch_hz) / 440.0);
      v.next_note = std::clamp(static_cast<int>(std::lround(note)), p.note_min, p.note_max);
    } else {  // Blocked, or Ok with no length: no path this way
      kind = blocked_kind;
      level = kind == Kind::BlockedTone ? p.master_gain * p.blocked_level : 0.f;
      v.next_note = p.blocked_note;
    }
    if (kind != v.kind) {
      v.kind = kind;
      v.restart = true;
      // A sound of a new kind starts unequalised until its first onset sets the note's gain.
      if (kind != Kind::OkTone) v.eq = 1.f;
    }
    v.level = level;
    m.apply_level(v);
  }
}

void AudioRenderer::update_hazards(const std::vector<Obstacle>& obstacles) {
  Impl& m = *impl_;
  const Params& p = m.params;
  const HazardParams& h = p.hazards;
  for (std::size_t i = 0; i < obstacles.size(); ++i) {
    const Obstacle& o = obstacles[i];
    if (!std::isfinite(o.bearing_deg) || !std::isfinite(o.distance_m) || o.distance_m < 0.f)
      throw InputError("AudioRenderer::update_hazards: obstacle " + str(static_cast<double>(i)) +
                       " (id " + str(o.id) + ", bearing " + str(o.bearing_deg) + " deg, distance " +
                       str(o.distance_m) +
                       " m): needs a finite bearing and a finite, non-negative distance");
  }
  audio_detail::ContextScope scope(m.context);
  // The nearest max_hazards candidates, by insertion into a fixed array (no allocation).
  struct Pick {
    const Obstacle* o = nullptr;
    float warn = 0.f;
  };
  std::array<Pick, kMaxHazards> pick{};
  int picked = 0;
  if (!m.no_data) {
    for (const Obstacle& o : obstacles) {
      const float warn = o.kind == HazardKind::Body ? h.body_warning_m : h.warning_m;
      if (!(warn > 0.f) || o.distance_m > warn) continue;
      int at = picked;
      while (at > 0 && pick[static_cast<std::size_t>(at - 1)].o->distance_m > o.distance_m) --at;
      if (at >= m.hazards) continue;
      for (int k = std::min(picked, m.hazards - 1); k > at; --k)
        pick[static_cast<std::size_t>(k)] = pick[static_cast<std::size_t>(k - 1)];
      pick[static_cast<std::size_t>(at)] = {&o, warn};
      picked = std::min(picked + 1, m.hazards);
    }
  }
  // A voice keeps following the obstacle (id) it already plays; the others take the free voices.
  std::array<bool, kMaxHazards> placed{};
  std::array<bool, kMaxHazards> used{};
  const auto assign = [&](Voice& v, const Pick& pk) {
    const Obstacle& o = *pk.o;
    const bool same = v.kind == Kind::Hazard && v.hazard_id == o.id && v.hazard_kind == o.kind;
    if (!same) {
      v.kind = Kind::Hazard;
      v.restart = true;
    }
    v.hazard_id = o.id;
    v.hazard_kind = o.kind;
    const float span = pk.warn - h.near_m;
    v.urgency = std::clamp(1.f - (o.distance_m - h.near_m) / span, 0.f, 1.f);
    v.level = p.master_gain * (h.level_far + (h.level_near - h.level_far) * v.urgency);
    const float limit = 90.f / p.azimuth_scale;
    m.place(v, std::clamp(o.bearing_deg, -limit, limit));
    m.apply_level(v);
  };
  for (int k = 0; k < picked; ++k) {
    const Obstacle& o = *pick[static_cast<std::size_t>(k)].o;
    for (int s = 0; s < m.hazards; ++s) {
      Voice& v = m.voices[static_cast<std::size_t>(m.n + 1 + s)];
      if (!used[static_cast<std::size_t>(s)] && v.kind == Kind::Hazard && o.id > 0 &&
          v.hazard_id == o.id) {
        assign(v, pick[static_cast<std::size_t>(k)]);
        used[static_cast<std::size_t>(s)] = placed[static_cast<std::size_t>(k)] = true;
        break;
      }
    }
  }
  for (int k = 0; k < picked; ++k) {
    if (placed[static_cast<std::size_t>(k)]) continue;
    for (int s = 0; s < m.hazards; ++s) {
      if (used[static_cast<std::size_t>(s)]) continue;
      Voice& v = m.voices[static_cast<std::size_t>(m.n + 1 + s)];
      v.hazard_id = -1;  // never matches: a new obstacle in this voice restarts its pattern
      assign(v, pick[static_cast<std::size_t>(k)]);
      used[static_cast<std::size_t>(s)] = true;
      break;
    }
  }
  for (int s = 0; s < m.hazards; ++s) {
    if (used[static_cast<std::size_t>(s)]) continue;
    Voice& v = m.voices[static_cast<std::size_t>(m.n + 1 + s)];
    if (v.kind != Kind::Silent) {
      v.kind = Kind::Silent;
      v.restart = true;
    }
    v.hazard_id = 0;
    v.level = 0.f;
    m.apply_level(v);
  }
  m.set_duck();
}

float AudioRenderer::equalisation_db(int sector, int note) const {
  if (sector < 0 || sector >= impl_->n || note < 0 || note > 127)
    throw std::out_of_range("AudioRenderer::equalisation_db: sector " + str(sector) + ", note " +
                            str(note));
  return static_cast<float>(
      20.0 *
      std::log10(
          impl_->eq_gain[static_cast<std::size_t>(sector) * 128 + static_cast<std::size_t>(note)]));
}

float AudioRenderer::measured_loudness_lufs(int sector, int note) const {
  if (sector < 0 || sector >= impl_->n || note < 0 || note > 127)
    throw std::out_of_range("AudioRenderer::measured_loudness_lufs: sector " + str(sector) +
                            ", note " + str(note));
  return impl_->eq_lufs[static_cast<std::size_t>(sector) * 128 + static_cast<std::size_t>(note)];
}

bool AudioRenderer::announce_door(const Door& door) {
  Impl& m = *impl_;
  const Params& p = m.params;
  if (!std::isfinite(door.bearing_deg) || !std::isfinite(door.distance_m) || door.distance_m < 0.f)
    throw InputError("AudioRenderer::announce_door: door " + str(door.id) + " (bearing " +
                     str(door.bearing_deg) + " deg, distance " + str(door.distance_m) +
                     " m): needs a finite bearing and a finite, non-negative distance");
  if (m.no_data) return false;
  audio_detail::ContextScope scope(m.context);
  const DoorParams& dp = p.door;
  Voice& v = m.voices[static_cast<std::size_t>(m.door_voice)];
  const int hi = dp.upper_note, lo = dp.upper_note - dp.interval_semitones;
  switch (door.state) {
    case DoorState::Open:  // rising: the way through
      v.door_notes = {lo, hi, hi};
      v.door_count = 2;
      break;
    case DoorState::Closed:  // falling: a door bell's "ding-dong"
      v.door_notes = {hi, lo, lo};
      v.door_count = 2;
      break;
    case DoorState::Ajar:  // rising, the upper note again
      v.door_notes = {lo, hi, hi};
      v.door_count = 3;
      break;
    case DoorState::Unknown:
      v.door_notes = {hi, hi, hi};
      v.door_count = 2;
      break;
  }
  const double x =
      std::clamp((double(door.distance_m) - dp.near_m) / (double(dp.far_m) - dp.near_m), 0.0, 1.0);
  v.door_gap_q = quanta_for_ms(dp.gap_near_ms + (dp.gap_far_ms - dp.gap_near_ms) * x, m.rate);
  v.kind = Kind::Door;
  v.restart = true;
  v.level = p.master_gain * dp.level;
  m.apply_level(v);
  const float limit = 90.f / p.azimuth_scale;
  m.place(v, std::clamp(door.bearing_deg, -limit, limit));
  m.set_duck();
  return true;
}

bool AudioRenderer::door_announcing() const {
  return impl_->voices[static_cast<std::size_t>(impl_->door_voice)].kind == Kind::Door;
}

int AudioRenderer::active_hazards() const {
  int count = 0;
  for (int s = 0; s < impl_->hazards; ++s)
    count += impl_->voices[static_cast<std::size_t>(impl_->n + 1 + s)].kind == Kind::Hazard;
  return count;
}

void AudioRenderer::render(float* interleaved_stereo, std::size_t frames) {
  Impl& m = *impl_;
  audio_detail::ContextScope scope(m.context);
  while (frames > 0) {
    if (m.out_pending == 0) m.step();
    const std::size_t n = std::min(frames, m.out_pending);
    std::memcpy(interleaved_stereo, m.out_block.data() + 2 * m.out_offset, 2 * n * sizeof(float));
    interleaved_stereo += 2 * n;
    frames -= n;
    m.out_pending -= n;
    m.out_offset += n;
    m.frames_out += static_cast<std::int64_t>(n);
  }
}

}  // namespace trav
