cmake_minimum_required(VERSION 3.18)
project(Parsimony VERSION 0.1.0 LANGUAGES CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(BUILD_TESTING "Build the tests" ON)
option(PARSIMONY_WERROR "Treat warnings as errors" OFF)
set(PARSIMONY_SANITIZE "" CACHE STRING "Sanitizer: address, undefined or thread (empty: none)")

add_compile_options(-Wall -Wextra)
if(PARSIMONY_WERROR)
  add_compile_options(-Werror)
endif()
if(PARSIMONY_SANITIZE)
  add_compile_options(-fsanitize=${PARSIMONY_SANITIZE} -fno-omit-frame-pointer)
  add_link_options(-fsanitize=${PARSIMONY_SANITIZE})
endif()

include(scripts/cmake/dependencies.cmake)

# Includes are rooted at the repository: #include "engine/rng.h".
set(PARSIMONY_ROOT ${CMAKE_CURRENT_SOURCE_DIR})

add_subdirectory(engine)
add_subdirectory(io)
add_subdirectory(models)
add_subdirectory(scheduler)

if(BUILD_TESTING)
  enable_testing()
  add_subdirectory(tests)
endif()
