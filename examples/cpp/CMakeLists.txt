# C++ examples. Two ways to build them:
#  - inside the pcpg tree: cmake -S . -B build -DPCPG_BUILD_EXAMPLES=ON -DPCPG_BUILD_PYTHON=OFF
#  - standalone, against an installed pcpg (as a controller project would):
#      cmake -S examples/cpp -B build-examples -DCMAKE_PREFIX_PATH=<install prefix>
#    (run_installed.sh does that end to end).
cmake_minimum_required(VERSION 3.18)
if(CMAKE_SOURCE_DIR STREQUAL CMAKE_CURRENT_SOURCE_DIR)
  project(pcpg_examples LANGUAGES CXX)
  if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
    set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
  endif()
  find_package(pcpg 0.1 CONFIG REQUIRED)
  message(STATUS "pcpg examples: pcpg ${pcpg_VERSION} from ${pcpg_DIR}")
endif()

# The numbers are shared with the Python examples (examples/*.py): the same number is the same
# topic in both languages (01 playback, 02 learning from a signal; 03 online learning is C++ only).
foreach(example 01_playback 02_learn_from_signal 03_online_learning)
  add_executable(${example} ${example}.cpp)
  target_link_libraries(${example} PRIVATE pcpg::pcpg)
  if(TARGET pcpg_options)  # in the tree: the project's warnings
    target_link_libraries(${example} PRIVATE pcpg_options)
  endif()
endforeach()

# In the tree with the tests on (tests/cpp/run.sh), ctest runs every example once.
if(PCPG_BUILD_TESTS)
  add_test(NAME example.01_playback COMMAND 01_playback - 1)
  add_test(NAME example.02_learn_from_signal COMMAND 02_learn_from_signal)
  add_test(NAME example.03_online_learning COMMAND 03_online_learning)
endif()
