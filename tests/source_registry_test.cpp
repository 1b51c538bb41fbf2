// SourceRegistry and the one source URI grammar (source_registry.hpp, docs/formats.md "Source
// URIs"): the parts of a URI, every malformed form with its reason, core's schemes opened through
// the registry (sim:, tum:, rec:, sim-live:), scenario hints from the simulator's scene metadata,
// and seeking through the FrameSetSource interface (what trav-run's --start-index/--start-stamp
// use, without knowing the source's type).
#include "traversable/source_registry.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "traversable/errors.hpp"
#include "traversable/recording.hpp"
#include "traversable/simulator.hpp"

namespace trav {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;
namespace fs = std::filesystem;

fs::path fresh_dir(const std::string& tag) {
  const fs::path p =
      fs::temp_directory_path() / ("trav_registry_test_" + tag + "_" +
                                   ::testing::UnitTest::GetInstance()->current_test_info()->name());
  fs::remove_all(p);
  return p;
}

// The ConfigError message of `f()`, or "" when it does not throw one.
template <class F>
std::string config_error(F f) {
  try {
    f();
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(SourceUriGrammar, SplitsSchemeTargetAndOptions) {
  SourceUri u = parse_source_uri("sim:office?frames=3&seed=7");
  EXPECT_EQ(u.uri, "sim:office?frames=3&seed=7");
  EXPECT_EQ(u.scheme, "sim");
  EXPECT_EQ(u.target, "office");
  ASSERT_EQ(u.options.size(), 2u);
  EXPECT_EQ(u.options.at("frames"), "3");
  EXPECT_EQ(u.option("seed").value_or(""), "7");
  EXPECT_FALSE(u.option("fps").has_value());

  // No target, options straight after the scheme (a camera with default device).
  u = parse_source_uri("realsense?ir=1");
  EXPECT_EQ(u.scheme, "realsense");
  EXPECT_EQ(u.target, "");
  EXPECT_EQ(u.options.at("ir"), "1");

  // The target runs to the first '?': colons after the first belong to it; so do '=' and '&'.
  u = parse_source_uri("openni2:1d27/0601@1/5?registration=0");
  EXPECT_EQ(u.target, "1d27/0601@1/5");
  u = parse_source_uri("tum:/data/a:b=c&d");
  EXPECT_EQ(u.scheme, "tum");
  EXPECT_EQ(u.target, "/data/a:b=c&d");
  EXPECT_TRUE(u.options.empty());

  // A scheme alone; an option with an empty value (the scheme's reader decides about it); a value
  // holding '=' and ':'.
  u = parse_source_uri("openni2");
  EXPECT_EQ(u.scheme, "openni2");
  EXPECT_EQ(u.target, "");
  u = parse_source_uri("sim-live:office?unplug=&x=a=b:c");
  EXPECT_EQ(u.scheme, "sim-live");
  EXPECT_EQ(u.options.at("unplug"), "");
  EXPECT_EQ(u.options.at("x"), "a=b:c");
}

TEST(SourceUriGrammar, MalformedUrisAreConfigErrorsSayingWhy) {
  struct Case {
    const char* uri;
    const char* why;
  };
  const Case cases[] = {
      {"", "no scheme"},
      {":office", "no scheme"},
      {"?frames=3", "no scheme"},
      {"/data/seq", "scheme '/data/seq' must start with a letter"},
      {"3d:x", "scheme '3d' must start with a letter"},
      {"s im:office", "may hold only letters, digits, '-' and '_'"},
      {"sim:office?frames", "option 'frames' must be key=value"},
      {"sim:office?=3", "option '=3' must be key=value"},
      {"sim:office?frames=3&&seed=1", "empty option"},
      {"sim:office?frames=3&", "empty option"},
      {"sim:office?", "empty option"},
      {"sim:office?frames=3&frames=4", "option 'frames' given twice"},
  };
  for (const Case& c : cases) {
    const std::string msg = config_error([&] { parse_source_uri(c.uri); });
    EXPECT_THAT(msg, AllOf(HasSubstr("source '" + std::string(c.uri) + "'"), HasSubstr(c.why)))
        << c.uri;
  }
}

TEST(UriOptionsReader, ReadsTypedValuesAndCollectsEveryProblem) {
  const SourceUri good = parse_source_uri("x:y?n=2.5&i=-4&f=1");
  UriOptions o(good, {"n", "i", "f", "absent"});
  EXPECT_DOUBLE_EQ(o.number("n", 0.0, -10, 10), 2.5);
  EXPECT_EQ(o.integer("i", 0, -10, 10), -4);
  EXPECT_TRUE(o.flag("f", false));
  EXPECT_DOUBLE_EQ(o.number("absent", 7.0, 0, 10), 7.0);
  EXPECT_NO_THROW(o.throw_if_problems());

  const SourceUri bad = parse_source_uri("x:y?n=abc&i=1.5&f=2&big=1e300&inf=inf&z=1&sp= 3");
  UriOptions b(bad, {"n", "i", "f", "big", "inf", "sp"});
  EXPECT_DOUBLE_EQ(b.number("n", 1.0, -10, 10), 1.0);  // the fallback, and a problem
  EXPECT_EQ(b.integer("i", 3, -10, 10), 3);
  EXPECT_FALSE(b.flag("f", false));
  b.number("big", 0.0, -1e6, 1e6);
  b.number("inf", 0.0, -1e6, 1e6);
  b.number("sp", 0.0, -1e6, 1e6);
  const std::string msg = config_error([&] { b.throw_if_problems(); });
  EXPECT_THAT(msg, HasSubstr("source 'x:y?n=abc"));
  EXPECT_THAT(msg, HasSubstr("option n=abc is not a number"));
  EXPECT_THAT(msg, HasSubstr("option i=1.5 is not an integer"));
  EXPECT_THAT(msg, HasSubstr("option f=2 must be 0 or 1"));
  EXPECT_THAT(msg, HasSubstr("option big=1e300 must be finite, in [-1000000, 1000000]"));
  EXPECT_THAT(msg, HasSubstr("option inf=inf must be finite"));
  EXPECT_THAT(msg, HasSubstr("option sp= 3 is not a number"));
  EXPECT_THAT(msg, HasSubstr("unknown option 'z' (known: n, i, f, big, inf, sp)"));
}

TEST(SourceRegistryCore, HasCoreSchemesOfTheirKindAndNoHardware) {
  const SourceRegistry r = SourceRegistry::core();
  EXPECT_EQ(r.schemes(SourceRegistry::Kind::Playback),
            (std::vector<std::string>{"rec", "sim", "tum"}));
  EXPECT_EQ(r.schemes(SourceRegistry::Kind::Live), (std::vector<std::string>{"sim-live"}));
  EXPECT_TRUE(r.schemes(SourceRegistry::Kind::Imu).empty());
  EXPECT_EQ(r.kind("sim:office"), SourceRegistry::Kind::Playback);
  EXPECT_EQ(r.kind("rec:/x"), SourceRegistry::Kind::Playback);
  EXPECT_EQ(r.kind("sim-live:office?loop=2"), SourceRegistry::Kind::Live);
  // Hardware schemes are trav::hw's, added by hw::register_sources() (hw_sources_test.cpp).
  EXPECT_FALSE(r.kind("openni2").has_value());
  EXPECT_FALSE(r.kind("lpms:/dev/ttyUSB0").has_value());
  EXPECT_FALSE(r.kind("foo:bar").has_value());
}

TEST(SourceRegistryCore, UnknownSchemeIsAnErrorNamingItAndTheKnownOnes) {
  const SourceRegistry r = SourceRegistry::core();
  const std::string msg = config_error([&] { r.open_playback("foo:bar"); });
  EXPECT_THAT(msg, HasSubstr("source 'foo:bar': unknown scheme 'foo'"));
  EXPECT_THAT(msg, HasSubstr("known: rec, sim, sim-live, tum"));
  EXPECT_THAT(msg, HasSubstr("tum:DIR"));
  EXPECT_THAT(config_error([&] { r.open_live("openni2"); }), HasSubstr("unknown scheme 'openni2'"));
  EXPECT_THAT(config_error([&] { r.hints("kinect:0"); }), HasSubstr("unknown scheme 'kinect'"));
  // The free function of frame_set_source.hpp is the same registry.
  EXPECT_THAT(config_error([&] { open_source("foo:bar"); }), HasSubstr("unknown scheme 'foo'"));
}

TEST(SourceRegistryCore, ASchemeOfAnotherKindIsRefusedSayingWhichItIs) {
  const SourceRegistry r = SourceRegistry::core();
  EXPECT_THAT(config_error([&] { r.open_playback("sim-live:office"); }),
              HasSubstr("'sim-live:' is a live source, not a playback source"));
  EXPECT_THAT(config_error([&] { r.open_live("sim:office"); }),
              HasSubstr("'sim:' is a playback source, not a live source"));
  EXPECT_THAT(config_error([&] { r.open_imu("sim:office"); }), HasSubstr("not an IMU"));
}

TEST(SourceRegistryCore, SimOpensTheSceneWithItsOptions) {
  const SourceRegistry r = SourceRegistry::core();
  std::unique_ptr<FrameSetSource> s = r.open_playback("sim:corridor?frames=3&fps=10&seed=5");
  EXPECT_EQ(s->describe(), "sim:corridor");
  ASSERT_TRUE(s->size().has_value());
  EXPECT_EQ(*s->size(), 3u);
  EXPECT_TRUE(s->has_ground_truth());
  auto* sim = dynamic_cast<SimSource*>(s.get());  // the test checks the options reached it
  ASSERT_NE(sim, nullptr);
  EXPECT_DOUBLE_EQ(sim->options().fps, 10.0);
  EXPECT_EQ(sim->options().seed, 5u);
  EXPECT_FALSE(sim->options().render_stereo);  // only on request
  FrameSet f;
  ASSERT_EQ(s->grab(f), FrameSetSource::Grab::Ok);
  EXPECT_EQ(f.stamp, sim->stamp_of(0));
  EXPECT_TRUE(f.ir_left.empty());
  EXPECT_EQ(f.color.cols, s->calibration().color.width);

  std::unique_ptr<FrameSetSource> st = r.open_playback("sim:corridor?frames=1&stereo=1");
  ASSERT_EQ(st->grab(f), FrameSetSource::Grab::Ok);
  EXPECT_FALSE(f.ir_left.empty());
}

TEST(SourceRegistryCore, SimRefusesBadOptionsCalibAndUnknownScenesByName) {
  const SourceRegistry r = SourceRegistry::core();
  std::string msg = config_error([&] { r.open_playback("sim:office?frames=abc&fog=1&walking=2"); });
  EXPECT_THAT(msg, HasSubstr("option frames=abc is not an integer"));
  EXPECT_THAT(msg, HasSubstr("option walking=2 must be 0 or 1"));
  EXPECT_THAT(msg, HasSubstr("unknown option 'fog' (known: frames, fps, seed, imu_rate, walking, "
                             "stereo, passive, noise, light, sun)"));
  SourceRegistry::Context ctx;
  ctx.calib = "tum-fr1";
  EXPECT_THAT(config_error([&] { r.open_playback("sim:office", ctx); }), HasSubstr("drop --calib"));
  EXPECT_THAT(config_error([&] { r.open_playback("sim:"); }), HasSubstr("nothing after 'sim:'"));
  EXPECT_THAT(config_error([&] { r.open_playback("sim:moon"); }), HasSubstr("office"));
}

TEST(SourceRegistryCore, TumAndRecTakeAFolderAndNoOptions) {
  const SourceRegistry r = SourceRegistry::core();
  EXPECT_THAT(config_error([&] { r.open_playback("tum:"); }), HasSubstr("nothing after 'tum:'"));
  EXPECT_THAT(config_error([&] { r.open_playback("rec:/tmp/x?fps=3"); }),
              HasSubstr("unknown option 'fps' (this scheme takes none)"));
  SourceRegistry::Context ctx;
  ctx.calib = "tum-fr1";
  try {
    r.open_playback("tum:/nonexistent/trav_seq", ctx);
    ADD_FAILURE() << "a missing TUM folder opened";
  } catch (const std::runtime_error& e) {
    EXPECT_THAT(std::string(e.what()), HasSubstr("/nonexistent/trav_seq"));
  }
}

// A recording written from the simulator, opened as rec:DIR through the registry: the frames come
// back with their stamps, and seek()/seek_stamp() work through the FrameSetSource interface.
TEST(SourceRegistryCore, RecOpensARecordingAndSeeksThroughTheInterface) {
  const fs::path dir = fresh_dir("rec");
  SimOptions so;
  so.frames = 4;
  SimSource sim("office", so);
  std::vector<Timestamp> stamps;
  {
    RecordingWriter w(dir.string(), sim.calibration());
    FrameSet f;
    while (sim.grab(f) == FrameSetSource::Grab::Ok) {
      stamps.push_back(f.stamp);
      w.write(f);
    }
    w.close();
  }
  ASSERT_EQ(stamps.size(), 4u);
  const SourceRegistry r = SourceRegistry::core();
  std::unique_ptr<FrameSetSource> src = r.open_playback("rec:" + dir.string());
  EXPECT_EQ(src->describe(), "rec:" + dir.string());
  ASSERT_EQ(src->size().value_or(0), 4u);
  FrameSet f;
  ASSERT_TRUE(src->seek(2));
  ASSERT_EQ(src->grab(f), FrameSetSource::Grab::Ok);
  EXPECT_EQ(f.stamp, stamps[2]);
  // Backwards by stamp: one ns after frame 0 gives frame 1.
  ASSERT_TRUE(src->seek_stamp(stamps[0] + 1));
  ASSERT_EQ(src->grab(f), FrameSetSource::Grab::Ok);
  EXPECT_EQ(f.stamp, stamps[1]);
  // Past the end: refused, and the source has not moved.
  EXPECT_FALSE(src->seek_stamp(stamps[3] + 1));
  EXPECT_FALSE(src->seek(4));
  ASSERT_EQ(src->grab(f), FrameSetSource::Grab::Ok);
  EXPECT_EQ(f.stamp, stamps[2]);
  fs::remove_all(dir);
}

TEST(SourceRegistryCore, SimSeeksByIndexButNotByStamp) {
  std::unique_ptr<FrameSetSource> s = SourceRegistry::core().open_playback("sim:office?frames=5");
  FrameSetSource& src = *s;
  ASSERT_TRUE(src.seek(3));
  FrameSet f;
  ASSERT_EQ(src.grab(f), FrameSetSource::Grab::Ok);
  EXPECT_EQ(f.stamp, dynamic_cast<SimSource&>(src).stamp_of(3));
  EXPECT_FALSE(src.seek(5));
  EXPECT_FALSE(src.seek_stamp(f.stamp));  // documented: the simulator cannot seek by stamp
}

TEST(SourceRegistryCore, SimLiveGivesSensorsSyncCalibrationAndHints) {
  const SourceRegistry r = SourceRegistry::core();
  std::vector<std::string> said;
  SourceRegistry::Context ctx;
  ctx.progress = [&said](const std::string& s) { said.push_back(s); };
  SourceRegistry::LiveSensors live =
      r.open_live("sim-live:school_road?loop=2&unplug=1&replug=2", ctx);
  ASSERT_EQ(said.size(), 1u);
  EXPECT_EQ(said[0], "sim-live:school_road: rendering 2 frames to replay live...");
  EXPECT_EQ(live.hints.environment, ScenarioHints::Environment::Outdoor);
  EXPECT_EQ(live.hints.scene, "school_road");
  EXPECT_DOUBLE_EQ(live.sync.color.rate_hz, 30.0);
  EXPECT_DOUBLE_EQ(live.sync.depth.rate_hz, 30.0);
  EXPECT_DOUBLE_EQ(live.sync.imu.rate_hz, 200.0);
  EXPECT_EQ(live.calibration.color.width, 640);
  SensorSet set = live.open(steady_now());
  EXPECT_TRUE(set.color && set.depth && set.imu);
  EXPECT_FALSE(set.stereo);
  // Before the replug time the device is away: reopen() throws, as a camera that is unplugged.
  EXPECT_THROW(live.reopen(), InputError);

  // The default scene is office; --calib replaces the rig's calibration.
  ctx.calib = "tum-fr1";
  SourceRegistry::LiveSensors office = r.open_live("sim-live:?loop=2", ctx);
  EXPECT_EQ(office.hints.scene, "office");
  EXPECT_EQ(office.hints.environment, ScenarioHints::Environment::Indoor);
  EXPECT_DOUBLE_EQ(office.calibration.color.fx, calibration_preset("tum-fr1").color.fx);
}

TEST(SourceRegistryCore, SimLiveRefusesBadFaultsBeforeRendering) {
  const SourceRegistry r = SourceRegistry::core();
  bool rendered = false;
  SourceRegistry::Context ctx;
  ctx.progress = [&rendered](const std::string&) { rendered = true; };
  EXPECT_THAT(config_error([&] { r.open_live("sim-live:office?unplug=1&replug=inf", ctx); }),
              HasSubstr("option replug=inf must be finite, in [-1000000, 1000000]"));
  EXPECT_THAT(config_error([&] { r.open_live("sim-live:office?lag=1", ctx); }),
              HasSubstr("unknown option 'lag' (known: unplug, replug, gone, imu_stall, imu_resume, "
                        "burst_at, burst_frames, projector_off, projector_on, loop, light, sun, "
                        "stereo, passive)"));
  EXPECT_THAT(config_error([&] { r.open_live("sim-live:office?unplug=2&replug=1", ctx); }),
              HasSubstr("replug_at_s"));
  EXPECT_THAT(config_error([&] { r.open_live("sim-live:office?projector_on=1", ctx); }),
              HasSubstr("SimLiveFaults::projector_on_at_s = 1: must be > projector_off_at_s"));
  EXPECT_THAT(config_error([&] { r.open_live("sim-live:office?projector_off=nan", ctx); }),
              HasSubstr("projector_off"));
  EXPECT_FALSE(rendered);
}

TEST(ScenarioHintsFromTheRegistry, ComeFromTheSimulatorsSceneMetadata) {
  const SourceRegistry r = SourceRegistry::core();
  EXPECT_EQ(r.hints("sim:school_road?frames=3").environment, ScenarioHints::Environment::Outdoor);
  EXPECT_EQ(r.hints("sim:office").environment, ScenarioHints::Environment::Indoor);
  EXPECT_EQ(r.hints("sim:office").scene, "office");
  EXPECT_EQ(r.hints("sim-live:open_field").environment, ScenarioHints::Environment::Outdoor);
  EXPECT_EQ(r.hints("sim:moon").environment,
            ScenarioHints::Environment::Unknown);  // opening says why
  EXPECT_EQ(r.hints("tum:/data/seq").environment, ScenarioHints::Environment::Unknown);
  EXPECT_EQ(r.hints("rec:/data/rec").scene, "");
  EXPECT_THROW(r.hints("sim:office?frames"), ConfigError);
}

// The metadata is the scene itself: for every built-in scene, what the registry says without
// rendering is what the rendering simulator says.
TEST(ScenarioHintsFromTheRegistry, SceneMetadataMatchesTheRenderedSceneForEveryScene) {
  const std::vector<std::string> names = sim_scene_names();
  ASSERT_GE(names.size(), 10u);
  int outdoor = 0;
  for (const std::string& name : names) {
    const std::optional<SimSceneInfo> info = sim_scene_info(name);
    ASSERT_TRUE(info.has_value()) << name;
    EXPECT_EQ(info->name, name);
    SimOptions o;
    o.frames = 1;
    EXPECT_EQ(info->outdoor, SimSource(name, o).outdoor()) << name;
    outdoor += info->outdoor ? 1 : 0;
  }
  EXPECT_EQ(outdoor, 5);  // school_road, playground, open_field, hazard_street, verge_street
  EXPECT_FALSE(sim_scene_info("moon").has_value());
  EXPECT_TRUE(sim_scene_info("hazard_street")->outdoor);
}

TEST(SourceRegistryCustom, SchemesAreRegisteredOnceWithAValidName) {
  SourceRegistry r;
  int opened = 0;
  r.add_playback("fake", "fake:NAME",
                 [&opened](const SourceUri& u, const SourceRegistry::Context&) {
                   ++opened;
                   return SourceRegistry::core().open_playback("sim:" + u.target + "?frames=1");
                 });
  EXPECT_EQ(r.kind("fake:office"), SourceRegistry::Kind::Playback);
  EXPECT_EQ(r.open_playback("fake:office")->describe(), "sim:office");
  EXPECT_EQ(opened, 1);
  EXPECT_EQ(r.hints("fake:office").environment,
            ScenarioHints::Environment::Unknown);  // no hints given
  EXPECT_EQ(r.usage(SourceRegistry::Kind::Playback), "fake:NAME");
  const auto any = [](const SourceUri&,
                      const SourceRegistry::Context&) -> std::unique_ptr<FrameSetSource> {
    return nullptr;
  };
  EXPECT_THAT(config_error([&] { r.add_playback("fake", "", any); }),
              HasSubstr("'fake' is registered already"));
  EXPECT_THAT(config_error([&] { r.add_playback("no:colon", "", any); }),
              HasSubstr("may hold only"));
  EXPECT_THAT(config_error([&] { r.add_playback("", "", any); }), HasSubstr("no scheme"));
  EXPECT_THAT(config_error([&] { r.add_playback("empty", "", {}); }),
              HasSubstr("without an opener"));
}

}  // namespace
}  // namespace trav
