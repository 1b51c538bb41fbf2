#pragma once
/// \file audio_renderer.hpp
/// Direction cues -> spatial audio (separate target trav::audio; firmware may leave it out).
///
/// Yang 2016's stereophonic interface: one instrument per direction, placed at that direction
/// around the head; louder = longer traversable path, higher pitch = wider path. Per sector a
/// FluidSynth General MIDI instrument (TimGM6mb sound font) is rendered into its own mono buffer;
/// OpenAL Soft places each mono source at the sector's azimuth with HRTF on and mixes them to
/// stereo. Rendering always runs through an OpenAL Soft *loopback* device (ALC_SOFT_loopback), so
/// the offline WAV path and the live path go through the same spatialiser and the output is a
/// deterministic function of the update()/render() call sequence. Live playback hands the rendered
/// stereo to a DeviceSink.
///
/// Sounds (docs/audio.md):
///  - Ok cue: a note of the sector's instrument re-triggered every `period_ms`, lasting `note_ms`;
///    pitch = nearest MIDI note to cue.pitch_hz, amplitude = master_gain * cue.gain^loudness_gamma.
///  - Blocked cue (or Ok with gain 0): silent by default (Yang: no sound = no path this way); a
///    profile may set `blocked_level` > 0 for a quiet low note instead.
///  - Unknown cue: `unknown_ticks` woodblock ticks per period at the sector's azimuth (never
///    silence).
///  - No data (stale sensors, update(..., true)): every sector and hazard falls silent and a fast
///    low square-wave trill plays inside the head (identical in both ears, not spatialised), below
///    the cues' pitch range and with a rhythm no cue has, so it can be told apart from any
///    direction's sound, from a hazard and from "all blocked" silence.
///  - Hazards (update_hazards()): a head-level overhang or a drop-off within
///  HazardParams::warning_m
///    gets a bell ping (head: one high note; drop-off: a falling pair) at its bearing, above the
///    cues' pitch range, repeated faster the nearer it is; the path instruments duck while a hazard
///    sounds.
///  - Doors (announce_door()): a short "doorbell" motif played ONCE per call at the door's bearing
///    -- two (ajar: three) vibraphone notes a major third apart, rising for an open door, falling
///    ("ding-dong") for a closed one, the upper note twice when the state is unknown; the time
///    between the notes grows with the distance (DoorParams). The path cues duck under it. When
///    to call it is DoorAnnouncer's decision (door_announcer.hpp).
///  - Loudness: each sector's instrument is equalised per note (BS.1770 K-weighted loudness of a
///    calibration note rendered offline at construction), so equal gain = equal loudness in every
///    direction.
///
/// Threads: the renderer starts none. OpenAL Soft starts one idle event thread per context, and
/// FluidSynth's sound-font loader leaves an idle OpenMP (libgomp) pool (OMP_NUM_THREADS=1 avoids
/// it). A DeviceSink's playback device runs OpenAL's own mixer thread. Not thread-safe: call
/// update() and render() from one thread (or serialise them).

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "traversable/audio_export.hpp"
#include "traversable/direction_sonifier.hpp"
#include "traversable/door_detector.hpp"
#include "traversable/hazards.hpp"

namespace trav {

class TRAV_AUDIO_EXPORT AudioRenderer {
 public:
  /// How FluidSynth is laid out behind the sectors. Both give the same sounds; the difference is
  /// cost (bench/audio_renderer_bench.cpp measures both).
  enum class SynthLayout : std::uint8_t {
    SharedSynth,     ///< one synth, one MIDI channel pair per sector, per-group outputs of
                     ///< fluid_synth_process
    SynthPerSector,  ///< one synth per sector (and one for the no-data sound)
  };
  /// Whether OpenAL Soft's HRTF must be used.
  enum class HrtfMode : std::uint8_t {
    Require,  ///< construction throws InputError when OpenAL cannot enable HRTF on the loopback
              ///< device
    Prefer,   ///< HRTF when available, else OpenAL's stereo panning (see hrtf_enabled())
    Off,      ///< OpenAL's stereo panning only
  };

  /// How hazards map to sound (Hu et al. 2020: no single mapping suits everyone, so it is a
  /// profile). Urgency x in [0, 1] = 1 - (distance - near_m) / (warning distance - near_m),
  /// clamped: 0 at the warning distance, 1 at near_m and nearer.
  struct HazardParams {
    /// m, [0.5, 10]: a Head or Dropoff obstacle sounds when its distance_m <= warning_m.
    float warning_m = 3.f;
    /// m, [0, warning_m]: a Body obstacle sounds when its distance_m <= body_warning_m. 0 (the
    /// default) = never: the direction cues already carry the free path length towards every
    /// obstacle; only what the cues cannot show (an overhang above the ground the cues judge, the
    /// ground ending) gets a hazard sound.
    float body_warning_m = 0.f;
    /// m, [0, 0.5 * warning_m], < body_warning_m when that is > 0: distance of maximum urgency.
    float near_m = 0.5f;
    /// ms: repetition interval at urgency 0 ([200, 2000]) and 1 ([2 * ping_ms + 20,
    /// interval_far_ms]); linear in urgency, re-read at every onset.
    float interval_far_ms = 700.f;
    float interval_near_ms = 140.f;
    /// ms, [20, 100]: length of one ping (the drop-off figure is two pings).
    float ping_ms = 50.f;
    /// [0, 1]: amplitude (times master_gain) at urgency 0 and 1, linear in urgency. At 1 a ping
    /// stands >= 6 dB above five full-gain path cues ducked by 18 dB (broadband, in the nearer
    /// ear),
    /// >= 10 dB above 1 kHz (tests/audio_hazards_test.cpp).
    float level_far = 1.f;
    float level_near = 1.f;
    /// semitones, [0, 12]: pitch rise at urgency 1 (rounded to semitones; 0 = fixed pitch).
    float pitch_rise_semitones = 0.f;
    /// dB, [0, 40]: attenuation of the path cues (tones and Unknown ticks) while any hazard sounds,
    /// so a hazard is never masked by the instruments.
    float duck_db = 18.f;
    /// [1, 3]: hazards sounding at once (the nearest ones).
    int max_hazards = 2;
    /// GM program of the pings ([0, 127]; 9 = Glockenspiel: bright, impulsive, above the cues).
    int program = 9;
    /// MIDI notes, each [0, 108] (room for the pitch rise): the Head ping, the Body ping, and the
    /// drop-off's falling pair (dropoff_note + 7, then dropoff_note).
    int head_note = 96;
    int body_note = 89;
    int dropoff_note = 84;

    /// Profile "beacon" (default): urgency is carried by rate alone (700 ms at the warning distance
    /// to 140 ms at 0.5 m, like a parking sensor); fixed pitch and level.
    static HazardParams beacon() { return HazardParams{}; }
    /// Profile "redundant": rate as beacon, plus pitch (+7 semitones) and level (0.5 -> 1, +6 dB)
    /// rising with urgency, and a deeper duck (24 dB): three cues for listeners who find rate alone
    /// weak.
    static HazardParams redundant() {
      HazardParams h;
      h.pitch_rise_semitones = 7.f;
      h.level_far = 0.5f;
      h.level_near = 1.f;
      h.duck_db = 24.f;
      return h;
    }
  };

  /// How a door announcement sounds (announce_door(); docs/audio.md, "Doors"). A motif heard once:
  /// a timbre (vibraphone: struck, ringing, mellow) none of the other sounds has, notes of
  /// note_ms whose onsets are gap_ms apart -- slower than any pattern of the cues (period_ms),
  /// the hazards' pings and the no-data trill -- and never repeated by itself.
  struct DoorParams {
    /// GM program of the motif ([0, 127]; 11 = Vibraphone).
    int program = 11;
    /// MIDI note of the motif's upper note, [12, 127] (76 = E5, 659 Hz).
    int upper_note = 76;
    /// semitones, [1, 12]: the lower note is upper_note - this (4: a major third, C5).
    int interval_semitones = 4;
    /// ms, [60, gap_near_ms - 50]: each note is held this long, then rings out; the >= 50 ms of
    /// release before the next note gives every note its own onset (held to the next one, the bar's
    /// sustain hid the second note's attack: 1 onset measured for 2 notes).
    float note_ms = 120.f;
    /// ms: onset-to-onset time of the notes at near_m ([150, gap_far_ms]) and at far_m
    /// ([gap_near_ms, 800]), linear in the distance between, clamped outside: "ding - dong" is
    /// slower the farther the door is.
    float gap_near_ms = 250.f;
    float gap_far_ms = 500.f;
    /// m: distances of gap_near_ms ([0, far_m)) and gap_far_ms ((near_m, 10]).
    float near_m = 1.f;
    float far_m = 5.f;
    /// [0, 1]: amplitude (times master_gain).
    float level = 0.8f;
    /// dB, [0, 40]: attenuation of the path cues while the motif sounds (the hazards' duck, when
    /// larger, wins).
    float duck_db = 12.f;
  };

  /// The "profile": instruments, mappings, update rate, levels. Defaults = Params::yang2016().
  struct Params {
    /// SoundFont 2 file with General MIDI presets; must be readable.
    std::string soundfont_path = "/usr/share/sounds/sf2/TimGM6mb.sf2";
    /// Hz, 44100 or 48000 (OpenAL Soft ships HRTF data sets at these rates); [8000, 192000] with
    /// hrtf = Off.
    int sample_rate_hz = 48000;
    /// >= 1, <= 7: number of cues update() expects (DirectionSonifier::Params::sectors).
    int sectors = 5;
    /// General MIDI program (0-based, [0, 127]) per sector, left to right; size == sectors.
    /// Default: nylon guitar, clarinet, choir "aah", violin, French horn - five instrument families
    /// (plucked, reed, voice, bowed, brass) whose fundamental is clear over 220-880 Hz
    /// (docs/audio.md; TimGM6mb's flute and organ presets were dropped: their octave is ambiguous).
    /// for_sectors() gives the documented choice for 1..7 sectors.
    std::vector<int> programs = {24, 71, 52, 40, 60};
    /// [0, 127]: MIDI velocity of every tone. Loudness is carried by amplitude, not velocity, so
    /// the gain -> level curve is exact and the timbre of a sector does not change with path
    /// length.
    int velocity = 100;
    /// ms, [100, 2000]: re-trigger period of every pattern (notes, ticks, no-data tones).
    /// Rounded to FluidSynth's 64-frame block.
    float period_ms = 300.f;
    /// ms, (0, period_ms - 20]: duration of a tone inside each period; the gap gives every period a
    /// fresh onset (onsets carry the interaural time cues that localise a source).
    float note_ms = 240.f;
    /// [0, 127]: lowest MIDI note; pitch_hz maps to the nearest note, clamped to [note_min,
    /// note_max].
    int note_min = 36;
    /// [note_min, 127]: highest MIDI note.
    int note_max = 96;
    /// (0, 4]: amplitude = master_gain * gain^loudness_gamma (1 = the sonifier's gain is
    /// amplitude).
    float loudness_gamma = 1.f;
    /// ms, [0, 200]: every level change (gain, state, no data) is a linear ramp this long.
    /// 0 = steps (audible clicks; only for diagnosis).
    float gain_ramp_ms = 20.f;
    /// [0, 4]: overall amplitude scale applied to every sound.
    float master_gain = 0.6f;
    /// (0, 3]: a source is placed at azimuth_scale * cue.azimuth_deg (1 = true direction; > 1
    /// spreads the sectors of a narrow camera FOV wider around the head). |result| must stay <= 90
    /// deg.
    float azimuth_scale = 1.f;
    /// deg, [-45, 45]: elevation of every source (negative = below ear level).
    float elevation_deg = 0.f;
    /// [0, 1]: amplitude (times master_gain) of a Blocked sector's quiet low note; 0 = silent
    /// (Yang).
    float blocked_level = 0.f;
    /// [0, 127]: MIDI note of the Blocked sound when blocked_level > 0.
    int blocked_note = 40;
    /// GM program of the Unknown ticks ([0, 127]; 115 = Woodblock).
    int unknown_program = 115;
    /// [0, 127]: MIDI note of the Unknown ticks.
    int unknown_note = 76;
    /// [1, 4]: Unknown ticks per period.
    int unknown_ticks = 2;
    /// ms, [40, period_ms / unknown_ticks]: spacing between the Unknown ticks.
    float unknown_tick_spacing_ms = 90.f;
    /// [0, 1]: amplitude (times master_gain) of the Unknown ticks.
    float unknown_level = 0.35f;
    /// GM program of the no-data trill ([0, 127]; 80 = Square Lead: a buzzy timbre no cue has).
    int no_data_program = 80;
    /// [0, 127]: the trill's two notes, alternating (50 = D3, 45 = A2: below the cues' default
    /// 220-880 Hz, and far below the hazards).
    int no_data_note_high = 50;
    /// [0, 127], != no_data_note_high.
    int no_data_note_low = 45;
    /// [2, 12]: trill pulses per burst; a burst starts every 2 * period_ms.
    int no_data_pulses = 6;
    /// ms, [40, 150]: pulse spacing (onset to onset); each pulse sounds for half of it.
    /// no_data_pulses * no_data_pulse_ms must leave >= 100 ms of silence in 2 * period_ms.
    float no_data_pulse_ms = 75.f;
    /// [0, 1]: amplitude (times master_gain) of the no-data trill.
    float no_data_level = 0.35f;
    /// Equalise each sector's instrument per note (BS.1770 K-weighted loudness of one note
    /// rendered alone at construction) so equal gain sounds equally loud in every direction.
    bool equalise_loudness = true;
    /// MIDI notes in [note_min, note_max], min <= max: the calibrated notes (default 57..81 =
    /// A3..A5, the sonifier's default 220-880 Hz); other notes use the nearest calibrated note's
    /// gain.
    int equalise_note_min = 57;
    int equalise_note_max = 81;
    /// LUFS, [-60, 0]: K-weighted loudness of one sector at amplitude 1 (before master_gain) after
    /// equalisation, measured on the mono signal given to the spatialiser.
    float equalise_target_lufs = -16.f;
    /// The hazard channel (update_hazards()); a profile.
    HazardParams hazards;
    /// The door announcement (announce_door()).
    DoorParams door;
    /// Frames rendered per internal step, multiple of 64 in [64, 4096]. Sets the latency:
    /// latency_frames() = 2 * block_frames (+ frames of a block not yet handed out).
    int block_frames = 256;
    /// FluidSynth layout; SharedSynth loads the sound font once (same per-block cost, 1/5 of the
    /// construction time and 40 % of the memory of SynthPerSector; docs/audio.md).
    SynthLayout synth_layout = SynthLayout::SharedSynth;
    /// HRTF policy on the loopback device (Prefer: fall back to panning, see hrtf_enabled()).
    HrtfMode hrtf = HrtfMode::Prefer;

    /// Yang 2016's five-instrument stereophonic profile (the defaults).
    static Params yang2016() { return Params{}; }
    /// yang2016() with `sectors` cues and the documented instruments for that count, left to
    /// right (docs/audio.md): from the seven [piano 0, guitar 24, clarinet 71, choir 52, violin
    /// 40, horn 60, accordion 21]: 1 = choir; 2 = clarinet, violin; 3 = guitar, choir, horn; 4 =
    /// guitar, clarinet, violin, horn; 5 = the default; 6 = the seven without the choir; 7 = all.
    /// Outside [1, 7] the Params come back with no programs, so validate() (and construction)
    /// report "sectors = N: must be in [1, 7]".
    static Params for_sectors(int sectors);
    /// Every violation, "AudioRenderer::Params::field = value: must be ..."; empty when valid.
    std::vector<std::string> validate() const;
  };

  /// Throws ConfigError (invalid Params or a program missing from the sound font) or InputError
  /// (unreadable sound font, OpenAL loopback unavailable, HRTF required but unavailable).
  explicit AudioRenderer(Params params);
  ~AudioRenderer();
  AudioRenderer(AudioRenderer&&) noexcept;
  AudioRenderer& operator=(AudioRenderer&&) noexcept;
  AudioRenderer(const AudioRenderer&) = delete;
  AudioRenderer& operator=(const AudioRenderer&) = delete;

  const Params& params() const;

  /// Sets the sounds from now on (cheap, no allocation). `cues` must hold params().sectors cues in
  /// sector order with finite azimuths (|azimuth * azimuth_scale| <= 90), and Ok cues gain in
  /// [0, 1] and pitch_hz > 0, else InputError (gain and pitch of Blocked/Unknown cues are ignored).
  /// `no_data` (stale sensors) overrides every cue with the no-data sound; the cues are then
  /// ignored entirely (they may be stale, garbage or empty), so this call cannot fail. A state or
  /// level change starts at the next rendered block; an Ok cue's new pitch is heard at its next
  /// onset (so notes never bend mid-way).
  void update(const std::vector<Cue>& cues, bool no_data);

  /// Sets the hazard sounds from now on (cheap, no allocation). From `obstacles` (any order, any
  /// kinds) the Head and Dropoff ones within hazards.warning_m and the Body ones within
  /// hazards.body_warning_m are candidates; the nearest hazards.max_hazards of them sound, each at
  /// its bearing (times azimuth_scale, clamped to +-90 deg), a voice following an obstacle by id.
  /// An empty list silences the channel. An obstacle with a non-finite bearing or a negative or
  /// non-finite distance is an InputError (and nothing changes). While update(..., true) has the
  /// no-data sound on, hazards are silent and the list is dropped (it is as stale as the cues):
  /// call update_hazards() after update() every frame.
  void update_hazards(const std::vector<Obstacle>& obstacles);

  /// Announces `door` once from the next rendered block: the motif of its state at its bearing
  /// (times azimuth_scale, clamped to +-90 deg), its note gap from its distance. A motif still
  /// playing is cut off by the new one. Returns false (and plays nothing) while the no-data sound
  /// is on: announcements are as stale as the cues then (and update(..., true) also silences a
  /// motif playing). A non-finite bearing or a negative or non-finite distance is an InputError.
  /// No allocation.
  bool announce_door(const Door& door);
  /// True from announce_door() until the motif's last note is released.
  bool door_announcing() const;

  /// Loudness equalisation applied to `sector`'s tone at MIDI `note`, dB (0 with
  /// equalise_loudness off); throws std::out_of_range outside [0, sectors) x [0, 127].
  float equalisation_db(int sector, int note) const;
  /// K-weighted loudness (LUFS) of `sector`'s calibration note at MIDI `note` before equalisation,
  /// at amplitude 1; NaN outside the calibrated notes or with equalise_loudness off.
  float measured_loudness_lufs(int sector, int note) const;
  /// Hazards sounding now (after the last update()/update_hazards()).
  int active_hazards() const;

  /// Renders the next `frames` frames of interleaved stereo float audio (L, R, L, R, ...) at
  /// sample_rate_hz(). No allocation after construction.
  void render(float* interleaved_stereo, std::size_t frames);

  int sample_rate_hz() const;
  /// True when OpenAL Soft's HRTF is spatialising the sources (else stereo panning).
  bool hrtf_enabled() const;
  /// Name of the HRTF data set in use ("default-48000"), empty without HRTF.
  const std::string& hrtf_name() const;
  /// Frames between an update() and its first effect at the output of render().
  std::size_t latency_frames() const;
  /// Frames rendered since construction.
  std::int64_t frames_rendered() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Where rendered stereo goes. Non-virtual interface: write() checks, then calls do_write().
class TRAV_AUDIO_EXPORT AudioSink {
 public:
  virtual ~AudioSink();
  AudioSink(const AudioSink&) = delete;
  AudioSink& operator=(const AudioSink&) = delete;
  /// Takes `frames` frames of interleaved stereo float audio at sample_rate_hz().
  void write(const float* interleaved_stereo, std::size_t frames);
  /// Frames write() can take now without dropping any (a file: unlimited).
  std::size_t writable_frames() const { return do_writable_frames(); }
  int sample_rate_hz() const { return sample_rate_hz_; }

 protected:
  explicit AudioSink(int sample_rate_hz);
  virtual void do_write(const float* interleaved_stereo, std::size_t frames) = 0;
  virtual std::size_t do_writable_frames() const = 0;

 private:
  int sample_rate_hz_;
};

/// A stereo WAV file written with libsndfile (already a dependency of FluidSynth). The header is
/// rewritten after every write, so a file cut short by a crash stays readable up to the last write.
class TRAV_AUDIO_EXPORT WavFileSink final : public AudioSink {
 public:
  enum class Encoding : std::uint8_t { Float32, Pcm16 };
  /// Throws InputError when `path` cannot be created; ConfigError for a rate outside [8000,
  /// 192000]. Pcm16 clips samples outside [-1, 1].
  WavFileSink(const std::string& path, int sample_rate_hz, Encoding encoding = Encoding::Float32);
  ~WavFileSink() override;
  /// Flushes and closes the file; later writes throw InputError. Called by the destructor.
  void close();
  std::int64_t frames_written() const { return frames_written_; }

 protected:
  void do_write(const float* interleaved_stereo, std::size_t frames) override;
  std::size_t do_writable_frames() const override;

 private:
  std::string path_;
  void* file_ = nullptr;  // SNDFILE*, kept opaque so libsndfile stays a private dependency
  std::int64_t frames_written_ = 0;
};

/// The default (or a named) playback device through OpenAL Soft (ALSA / PulseAudio backends).
/// Plays already-spatialised stereo unchanged (direct channels, device HRTF off). The caller paces
/// it: write about writable_frames() frames every few milliseconds. OpenAL's mixer thread plays.
class TRAV_AUDIO_EXPORT DeviceSink final : public AudioSink {
 public:
  struct Params {
    std::string device;          ///< OpenAL device name; empty = the system default
    int sample_rate_hz = 48000;  ///< Hz, [8000, 192000]: rate of the frames given to write()
    int buffer_frames = 480;     ///< frames per queued buffer, [64, 16384]
    int buffers = 4;             ///< queued buffers, [2, 16]; latency ~ buffers * buffer_frames
    /// Every problem, one message each ("DeviceSink::Params::<field> = <value>: must be ...");
    /// empty when valid. The device name is checked when opening (it names a device, not a rule).
    std::vector<std::string> validate() const;
  };
  /// Throws InputError naming the device when there is no playback device (as on a headless
  /// machine), ConfigError for invalid Params.
  explicit DeviceSink(Params params);
  ~DeviceSink() override;
  /// Frames dropped because every buffer was still queued (the caller wrote faster than real time).
  std::int64_t dropped_frames() const;
  /// Times playback ran dry and was restarted (the caller wrote too slowly).
  std::int64_t underruns() const;
  /// Frames written but not yet played: queued buffers (less what the device has played of the
  /// first) and the partly filled one.
  std::size_t queued_frames() const;
  /// Drops every frame written but not yet played, so that what is written next is heard next;
  /// returns how many were dropped. LiveAudio calls it when the no-data state changes: the queue
  /// holds up to buffers x buffer_frames of cues rendered from data the run no longer has, and an
  /// alarm queued behind them would be heard that much later (docs/live_run.md, "No data within
  /// 200 ms"). The restart that follows is not counted as an underrun.
  std::int64_t discard_queued();
  /// Frames dropped by discard_queued(), in total.
  std::int64_t discarded_frames() const;
  /// The name OpenAL reports for the opened device.
  const std::string& device_name() const;

 protected:
  void do_write(const float* interleaved_stereo, std::size_t frames) override;
  std::size_t do_writable_frames() const override;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace trav
