# trav::audio: cues -> spatial audio. FluidSynth (instruments), OpenAL Soft (HRTF spatialisation,
# loopback rendering, playback devices) and libsndfile (WAV files; already a dependency of
# FluidSynth) are private: the public header exposes trav types only.
find_package(PkgConfig REQUIRED)
pkg_check_modules(TRAV_FLUIDSYNTH REQUIRED IMPORTED_TARGET fluidsynth>=2.0)
pkg_check_modules(TRAV_OPENAL REQUIRED IMPORTED_TARGET openal>=1.19)
pkg_check_modules(TRAV_SNDFILE REQUIRED IMPORTED_TARGET sndfile)

set(TRAV_AUDIO_SOURCES
  audio_out.cpp
  audio_renderer.cpp
  audio_sinks.cpp)
add_library(traversable_audio ${TRAV_AUDIO_SOURCES})
add_library(trav::audio ALIAS traversable_audio)

include(GenerateExportHeader)
generate_export_header(traversable_audio
                       BASE_NAME TRAV_AUDIO
                       EXPORT_FILE_NAME ${PROJECT_BINARY_DIR}/include/traversable/audio_export.hpp)
install(FILES ${PROJECT_BINARY_DIR}/include/traversable/audio_export.hpp
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/traversable)

target_link_libraries(traversable_audio
  PUBLIC trav::traversable
  PRIVATE opencv_imgproc
  PRIVATE $<BUILD_INTERFACE:PkgConfig::TRAV_FLUIDSYNTH>
          $<BUILD_INTERFACE:PkgConfig::TRAV_OPENAL>
          $<BUILD_INTERFACE:PkgConfig::TRAV_SNDFILE>)
if(NOT BUILD_SHARED_LIBS)
  target_compile_definitions(traversable_audio PUBLIC TRAV_AUDIO_STATIC_DEFINE)
  # An installed static archive still needs the three libraries at the consumer's link step; the
  # pkg-config imported targets do not exist there, so name the plain libraries.
  target_link_libraries(traversable_audio INTERFACE
    "$<INSTALL_INTERFACE:fluidsynth>" "$<INSTALL_INTERFACE:openal>" "$<INSTALL_INTERFACE:sndfile>")
endif()
set_target_properties(traversable_audio PROPERTIES
  VERSION ${PROJECT_VERSION}
  SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR}
  OUTPUT_NAME traversable_audio
  EXPORT_NAME audio   # installed package: trav::audio, the same name as in the build tree
  POSITION_INDEPENDENT_CODE ON)
trav_set_warnings(traversable_audio)
