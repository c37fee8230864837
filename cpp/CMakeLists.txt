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
  src/tempo.cpp
  src/metrics.cpp
  src/afs.cpp
)
add_library(pcpg::pcpg ALIAS pcpg)
# GCC 12 at -O3 spends more than ten minutes in value-range propagation on rsl.cpp's round loop
# (against 9 s at -O2). That file orchestrates rounds; the hot steps are in learner.cpp and
# batch.cpp, which keep -O3. tests/cpp applies the same to its guarded copy of the core.
set(PCPG_RSL_COMPILE_OPTIONS "$<$<AND:$<CXX_COMPILER_ID:GNU>,$<CONFIG:Release>>:-O2>" CACHE INTERNAL "")
set_source_files_properties(src/rsl.cpp PROPERTIES COMPILE_OPTIONS "${PCPG_RSL_COMPILE_OPTIONS}")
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
