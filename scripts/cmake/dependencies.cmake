# Every external dependency is found here and nowhere else, so that a reader
# sees in one place what Parsimony needs and which Debian package brings it
# (scripts/setup.sh installs them).

find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs ml ximgproc)  # libopencv-dev libopencv-contrib-dev
find_package(Eigen3 3.3 REQUIRED NO_MODULE)                                # libeigen3-dev
find_package(OpenMP REQUIRED COMPONENTS CXX)                               # g++ (libgomp)
find_package(nlohmann_json 3 REQUIRED)                                     # nlohmann-json3-dev
find_package(glog REQUIRED)                                                # libgoogle-glog-dev
find_package(Threads REQUIRED)
# io/ reads PNG and JPEG with the libraries themselves, to keep their messages
# off stderr and to see a damaged JPEG (OpenCV decodes it silently).
find_package(PNG REQUIRED)                                                 # libpng-dev
find_package(JPEG REQUIRED)                                                # libjpeg-dev

if(BUILD_TESTING)
  find_package(GTest REQUIRED)                                             # libgtest-dev
  find_package(Boost 1.70 REQUIRED)                                        # libboost-dev (chi-square in tests)
  find_program(RSVG_CONVERT rsvg-convert REQUIRED)                         # librsvg2-bin
  find_program(CHROMIUM chromium REQUIRED)                                 # chromium (clipart SVG renders alike)
endif()

# Used by the models (sketch fitting, Delaunay point processes, region outlines).
find_package(CGAL 5 REQUIRED)                                              # libcgal-dev
find_package(Ceres 2 REQUIRED)                                             # libceres-dev
find_package(PkgConfig REQUIRED)
pkg_check_modules(FLANN REQUIRED IMPORTED_TARGET flann)                    # libflann-dev
find_path(POTRACE_INCLUDE_DIR potracelib.h REQUIRED)                       # libpotrace-dev
find_library(POTRACE_LIBRARY potrace REQUIRED)
add_library(parsimony_potrace INTERFACE)
target_include_directories(parsimony_potrace INTERFACE ${POTRACE_INCLUDE_DIR})
target_link_libraries(parsimony_potrace INTERFACE ${POTRACE_LIBRARY})
