# The core library. Add new sources to this list; nothing else needs to change for them
# (the tests' allocation-guard build and the install rules take the list from the target).
add_library(pcpg STATIC
  src/result.cpp
  src/learner.cpp
  src/batch.cpp
  src/pattern.cpp
  src/pattern_generator.cpp
  src/pattern_io.cpp
  src/rsl.cpp
  src/rsl_stages.cpp
  src/tempo.cpp
  src/metrics.cpp
  src/fidelity.cpp
  src/afs.cpp
)
add_library(pcpg::pcpg ALIAS pcpg)
target_include_directories(pcpg PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
# Eigen is in the public headers: consumers need it (the installed config finds it).
# pcpg_options (warnings, sanitizers) and nlohmann_json (used only inside pattern_io.cpp, header
# only) are build-time details: $<BUILD_INTERFACE:...> keeps them out of the exported target, so
# a program linking the installed pcpg::pcpg needs neither.
target_link_libraries(pcpg
  PUBLIC Eigen3::Eigen
  PRIVATE $<BUILD_INTERFACE:pcpg_options> $<BUILD_INTERFACE:nlohmann_json::nlohmann_json>)
target_compile_features(pcpg PUBLIC cxx_std_17)
set_target_properties(pcpg PROPERTIES EXPORT_NAME pcpg)
