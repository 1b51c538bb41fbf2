find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
set(TRAV_APP_COMMON
  common/live_app.cpp)
add_library(trav_app_common STATIC ${TRAV_APP_COMMON})
target_include_directories(trav_app_common PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
# The OpenCV modules the apps call, not ${OpenCV_LIBS}: a module linked and unused (highgui, with Qt
# behind it) is still loaded at every start under the sanitizers' --no-as-needed link.
target_link_libraries(trav_app_common PUBLIC trav::traversable opencv_core opencv_imgproc opencv_imgcodecs
                                             opencv_calib3d CLI11::CLI11 nlohmann_json::nlohmann_json)
foreach(t trav::audio trav::hw)
  if(TARGET ${t})
    target_link_libraries(trav_app_common PUBLIC ${t})
    string(REPLACE "trav::" "" short ${t})
    string(TOUPPER ${short} upper)
    target_compile_definitions(trav_app_common PUBLIC TRAV_HAVE_${upper}=1)
  endif()
endforeach()
trav_set_warnings(trav_app_common)

foreach(app trav-run trav-calibrate)
  string(REPLACE "-" "_" src ${app})
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${src}.cpp)
    add_executable(${app} ${src}.cpp)
    target_link_libraries(${app} PRIVATE trav_app_common)
    trav_set_warnings(${app})
    install(TARGETS ${app} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  endif()
endforeach()
