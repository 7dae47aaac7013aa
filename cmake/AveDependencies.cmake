# Every third-party dependency is found here, once, from Debian 12 packages (tools/setup.sh).
find_package(Threads REQUIRED)
find_package(fmt REQUIRED)
find_package(spdlog REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3.11 REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(GDAL REQUIRED)
find_package(GEOS 3.11 REQUIRED)
find_package(TinyGLTF REQUIRED)
find_package(EXPAT REQUIRED)
find_package(ZLIB REQUIRED)
find_package(BZip2 REQUIRED)
find_package(CURL REQUIRED)
# libcrypto: SHA-256 of stored images (ave_ingest_store), base64 of recorded frames (ave_ingest_recording).
find_package(OpenSSL REQUIRED)

# GeographicLib ships only a find module on Debian.
list(APPEND CMAKE_MODULE_PATH /usr/share/cmake/geographiclib)
find_package(GeographicLib REQUIRED)
add_library(ave_dep_geographiclib INTERFACE)
target_include_directories(ave_dep_geographiclib SYSTEM INTERFACE ${GeographicLib_INCLUDE_DIRS})
target_link_libraries(ave_dep_geographiclib INTERFACE ${GeographicLib_LIBRARIES})

# libosmium and protozero are header-only; osmium's readers need expat, zlib, bzip2 and threads.
find_path(OSMIUM_INCLUDE_DIR osmium/version.hpp REQUIRED)
find_path(PROTOZERO_INCLUDE_DIR protozero/version.hpp REQUIRED)
add_library(ave_dep_osmium INTERFACE)
target_include_directories(ave_dep_osmium SYSTEM INTERFACE ${OSMIUM_INCLUDE_DIR} ${PROTOZERO_INCLUDE_DIR})
target_link_libraries(ave_dep_osmium INTERFACE EXPAT::EXPAT ZLIB::ZLIB BZip2::BZip2 Threads::Threads)

if(AVE_BUILD_TESTS)
  find_package(GTest REQUIRED)
endif()
if(AVE_BUILD_BENCH)
  find_package(benchmark REQUIRED)
endif()

# Photos and the store.
find_package(exiv2 REQUIRED CONFIG)
find_package(libheif CONFIG)
find_package(SQLite3 REQUIRED)

# Rendering and the viewer: OpenGL through libepoxy, EGL for offscreen contexts, GLFW windows,
# Dear ImGui (Debian's static library includes the GLFW and OpenGL 3 backends), OpenCV codecs.
find_package(PkgConfig REQUIRED)
pkg_check_modules(EPOXY REQUIRED IMPORTED_TARGET epoxy)
pkg_check_modules(EGL REQUIRED IMPORTED_TARGET egl)
find_package(glfw3 3.3 REQUIRED)
pkg_check_modules(IMGUI REQUIRED IMPORTED_TARGET imgui)
find_package(OpenCV 4.6 REQUIRED COMPONENTS core imgproc imgcodecs)
add_library(ave_dep_opencv INTERFACE)
target_include_directories(ave_dep_opencv SYSTEM INTERFACE ${OpenCV_INCLUDE_DIRS})
target_link_libraries(ave_dep_opencv INTERFACE ${OpenCV_LIBS})
# Detection: OpenCV's DNN module (Darknet and ONNX YOLO models) and objdetect (the HOG people
# detector used when no model is configured).
find_package(OpenCV 4.6 REQUIRED COMPONENTS core imgproc imgcodecs dnn objdetect)
add_library(ave_dep_opencv_dnn INTERFACE)
target_include_directories(ave_dep_opencv_dnn SYSTEM INTERFACE ${OpenCV_INCLUDE_DIRS})
target_link_libraries(ave_dep_opencv_dnn INTERFACE opencv_core opencv_imgproc opencv_imgcodecs opencv_dnn opencv_objdetect)

# The daemon: device backends (hidapi over hidraw, libusb, libcamera, gpsd), recording
# compression (zstd, lz4), the service manager (libsystemd); umockdev only for the tests.
pkg_check_modules(HIDAPI REQUIRED IMPORTED_TARGET hidapi-hidraw)
pkg_check_modules(LIBUSB REQUIRED IMPORTED_TARGET libusb-1.0)
pkg_check_modules(LIBCAMERA REQUIRED IMPORTED_TARGET libcamera)
pkg_check_modules(LIBGPS REQUIRED IMPORTED_TARGET libgps)
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)
pkg_check_modules(LZ4 REQUIRED IMPORTED_TARGET liblz4)
pkg_check_modules(SYSTEMD REQUIRED IMPORTED_TARGET libsystemd)
if(AVE_BUILD_TESTS)
  pkg_check_modules(UMOCKDEV REQUIRED IMPORTED_TARGET umockdev-1.0)
endif()
