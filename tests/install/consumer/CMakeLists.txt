# Tiny consumers of the installed package: prove find_package(traversable CONFIG) works from an
# installed tree with only what the package's config file finds. CONSUMER = core | hw | audio.
cmake_minimum_required(VERSION 3.22)
project(trav_consumer LANGUAGES CXX)
set(CONSUMER core CACHE STRING "core, hw or audio")
find_package(traversable CONFIG REQUIRED)
add_executable(consumer main_${CONSUMER}.cpp)
if(CONSUMER STREQUAL "core")
  target_link_libraries(consumer PRIVATE trav::traversable)
else()
  target_link_libraries(consumer PRIVATE trav::${CONSUMER})
endif()
