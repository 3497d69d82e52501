# What a bare-metal configure needs to link the tree's portable cores
# unchanged (the firmware, tests/m3): C++20, MinSizeRel by default, the
# warnings of the main tree, and imufuse_fusion_core and imufuse_drivers_core
# from ROOT/fusion and ROOT/drivers. Include it after project().
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE MinSizeRel CACHE STRING "Build type" FORCE)
endif()
option(IMUFUSE_WERROR "Make compiler warnings errors" OFF)
get_filename_component(IMUFUSE_ROOT ${CMAKE_CURRENT_LIST_DIR}/../../.. ABSOLUTE)
function(imufuse_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra)
  if(IMUFUSE_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
endfunction()
set(IMUFUSE_PORTABLE_ONLY ON)
add_subdirectory(${IMUFUSE_ROOT}/fusion ${CMAKE_BINARY_DIR}/fusion)
add_subdirectory(${IMUFUSE_ROOT}/drivers ${CMAKE_BINARY_DIR}/drivers)
