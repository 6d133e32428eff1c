# The compiled planning kernel, built by scikit-build-core (see pyproject.toml) into planner/.
cmake_minimum_required(VERSION 3.18...3.31)
project(detour_kernel LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

find_package(Python 3.11 COMPONENTS Interpreter Development.Module REQUIRED)
execute_process(
  COMMAND "${Python_EXECUTABLE}" -m nanobind --cmake_dir
  OUTPUT_STRIP_TRAILING_WHITESPACE OUTPUT_VARIABLE nanobind_ROOT)
find_package(nanobind CONFIG REQUIRED)

nanobind_add_module(_kernel NB_STATIC NOMINSIZE
  kernel/bindings.cpp
  kernel/static_map.cpp
  kernel/shortest_path.cpp
  kernel/moving.cpp
  kernel/timing.cpp
  kernel/safe_interval.cpp)
# -O3 rather than -O2: the safe-interval searches of the paper's 10-robot fleet ran 7 % faster
# (median of six paired runs; 2.6 % fewer instructions), scale-dyn-100 3-19 % (6 of 6 pairs), with
# every plan of the shared scenarios and fleets the same to the bit (no fast-math: IEEE semantics
# are kept). Link-time optimisation across the kernel's files gained nothing (1.2 % more
# instructions). -fno-math-errno: nothing reads errno, and without it every sqrt keeps a branch
# to the library call, which stops loops from vectorising; -fvect-cost-model=cheap: the default
# model vectorises only loops of a known trip count. Neither changes a floating-point result.
target_compile_options(_kernel PRIVATE -O3 -fno-math-errno -fvect-cost-model=cheap -Wall -Wextra)
# -DDETOUR_SANITIZE=ON (scripts/kernel-sanitizers): AddressSanitizer and UndefinedBehaviorSanitizer,
# every finding fatal, for running the test suite against an instrumented kernel. Never for a
# release: the Python process must preload libasan.
option(DETOUR_SANITIZE "build the kernel with ASan and UBSan" OFF)
if(DETOUR_SANITIZE)
  target_compile_options(_kernel PRIVATE -fsanitize=address,undefined -fno-sanitize-recover=all
                                         -fno-omit-frame-pointer -g)
  target_link_options(_kernel PRIVATE -fsanitize=address,undefined)
endif()
install(TARGETS _kernel LIBRARY DESTINATION planner)

# The bundled scenario files, for /docs examples and the viewer's list in an installed wheel (and so
# in the image): under <prefix>/share/detour/examples (service/examples.py looks there when there
# is no repository copy).
install(DIRECTORY examples/ DESTINATION ${SKBUILD_DATA_DIR}/share/detour/examples
        FILES_MATCHING PATTERN "*.json")
