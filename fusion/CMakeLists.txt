# The numeric core, in two targets:
#   imufuse_fusion_core  the per-sample path (calibration, lever arm, health,
#                        measurement fusion, the steady-state filter, the
#                        pipeline): portable, built for the Cortex-M3 too,
#                        and depending on nothing (not even Eigen);
#   imufuse_fusion       the host-only parts on top (Allan deviation, the array
#                        simulator, noise estimation).
# Both are built without exceptions or RTTI on every build, so anything that
# would stop the core linking into the LPC1768 firmware fails here first.
set(IMUFUSE_FUSION_CORE_SOURCES calibration.cpp lever_arm.cpp measurement_fusion.cpp pipeline.cpp sensor_health.cpp
                                sensor_health_names.cpp
                                steady_state_filter.cpp)
list(TRANSFORM IMUFUSE_FUSION_CORE_SOURCES PREPEND ${CMAKE_CURRENT_SOURCE_DIR}/src/)
add_library(imufuse_fusion_core STATIC ${IMUFUSE_FUSION_CORE_SOURCES})
target_include_directories(imufuse_fusion_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_compile_options(imufuse_fusion_core PRIVATE -fno-exceptions -fno-rtti)
# The firmware's choice (fusion/include/imufuse/fusion/real.hpp): the core in
# float. Only the portable builds offer it; the host tools and the daemon
# take the core in double.
if(IMUFUSE_PORTABLE_ONLY)
  option(IMUFUSE_FUSION_FLOAT "Build the fusion core in float (no FPU on the target)" OFF)
  if(IMUFUSE_FUSION_FLOAT)
    target_compile_definitions(imufuse_fusion_core PUBLIC IMUFUSE_FUSION_FLOAT)
    # Every silent promotion to double is a soft-double call in the loop.
    target_compile_options(imufuse_fusion_core PRIVATE -Wdouble-promotion)
  endif()
  # The capacity of the array, for the fusion and drivers cores alike.
  set(IMUFUSE_MAX_SENSORS 8 CACHE STRING "Sensors the portable cores are built for (at most 8)")
  target_compile_definitions(imufuse_fusion_core PUBLIC IMUFUSE_MAX_SENSORS=${IMUFUSE_MAX_SENSORS})
endif()
imufuse_warnings(imufuse_fusion_core)
if(IMUFUSE_PORTABLE_ONLY)
  return()
endif()
set_target_properties(imufuse_fusion_core PROPERTIES POSITION_INDEPENDENT_CODE ON)

file(GLOB IMUFUSE_FUSION_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
list(REMOVE_ITEM IMUFUSE_FUSION_SOURCES ${IMUFUSE_FUSION_CORE_SOURCES})
add_library(imufuse_fusion STATIC ${IMUFUSE_FUSION_SOURCES})
target_link_libraries(imufuse_fusion PUBLIC imufuse_fusion_core Eigen3::Eigen)
target_compile_definitions(imufuse_fusion PUBLIC EIGEN_MPL2_ONLY)
target_compile_options(imufuse_fusion PRIVATE -fno-exceptions -fno-rtti)
set_target_properties(imufuse_fusion PROPERTIES POSITION_INDEPENDENT_CODE ON)
imufuse_warnings(imufuse_fusion)
