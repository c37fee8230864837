# GoogleTest suites of the C++ core (PCPG_BUILD_TESTS=ON), run with ctest; see tests/cpp/run.sh.
find_package(GTest REQUIRED)
include(GoogleTest)

# The unit tests, against the library as shipped.
add_executable(pcpg_tests
  test_learner.cpp
  test_batch.cpp
  test_pattern.cpp
  test_pattern_io.cpp
  test_generator.cpp
  test_metrics.cpp
  test_fidelity.cpp
  test_rsl_stages.cpp)
target_link_libraries(pcpg_tests PRIVATE pcpg::pcpg pcpg_options nlohmann_json::nlohmann_json GTest::gtest_main)
# test_rsl_stages.cpp tests the stages of repeated suggestion learning, internal to the core.
target_include_directories(pcpg_tests PRIVATE "${PROJECT_SOURCE_DIR}/cpp/src")
gtest_discover_tests(pcpg_tests DISCOVERY_MODE PRE_TEST)

# The real-time proof (test_realtime.cpp) with operator new and malloc counted, against the
# shipped library ...
set(_pcpg_counter_definitions "")
if(PCPG_SANITIZE)
  set(_pcpg_counter_definitions PCPG_TEST_SANITIZE)  # the sanitizer owns malloc
endif()
add_executable(pcpg_realtime_tests test_realtime.cpp alloc_counter.cpp)
target_link_libraries(pcpg_realtime_tests PRIVATE pcpg::pcpg pcpg_options GTest::gtest_main)
target_compile_definitions(pcpg_realtime_tests PRIVATE ${_pcpg_counter_definitions})
gtest_discover_tests(pcpg_realtime_tests DISCOVERY_MODE PRE_TEST TEST_PREFIX "counted.")

# ... and against a copy of the core built with Eigen's heap guard (EIGEN_RUNTIME_NO_MALLOC and an
# eigen_assert that stays on under NDEBUG). The copy takes the core's own source list.
option(PCPG_TEST_EIGEN_GUARD "Also run the real-time tests against a core built with Eigen's heap guard" ON)
if(PCPG_TEST_EIGEN_GUARD)
get_target_property(_pcpg_sources pcpg SOURCES)
get_target_property(_pcpg_source_dir pcpg SOURCE_DIR)
set(_pcpg_guarded_sources "")
foreach(_source IN LISTS _pcpg_sources)
  if(IS_ABSOLUTE "${_source}")
    list(APPEND _pcpg_guarded_sources "${_source}")
  else()
    list(APPEND _pcpg_guarded_sources "${_pcpg_source_dir}/${_source}")
  endif()
endforeach()
add_library(pcpg_eigen_guarded STATIC EXCLUDE_FROM_ALL ${_pcpg_guarded_sources})
target_include_directories(pcpg_eigen_guarded PUBLIC "${_pcpg_source_dir}/include")
target_compile_definitions(pcpg_eigen_guarded PUBLIC EIGEN_RUNTIME_NO_MALLOC)
target_compile_options(pcpg_eigen_guarded PUBLIC -include "${CMAKE_CURRENT_SOURCE_DIR}/eigen_guard.hpp")
target_link_libraries(pcpg_eigen_guarded
  PUBLIC Eigen3::Eigen
  PRIVATE pcpg_options nlohmann_json::nlohmann_json)

add_executable(pcpg_realtime_guarded_tests test_realtime.cpp alloc_counter.cpp)
target_link_libraries(pcpg_realtime_guarded_tests PRIVATE pcpg_eigen_guarded pcpg_options GTest::gtest_main)
target_compile_definitions(pcpg_realtime_guarded_tests PRIVATE ${_pcpg_counter_definitions})
gtest_discover_tests(pcpg_realtime_guarded_tests DISCOVERY_MODE PRE_TEST TEST_PREFIX "eigen_guard.")
endif()

# Helper of tests/test_cross_language.py (PCPG_PATTERN_TOOL=<build>/tests/cpp/pattern_tool).
add_executable(pattern_tool pattern_tool.cpp)
target_link_libraries(pattern_tool PRIVATE pcpg::pcpg pcpg_options)
