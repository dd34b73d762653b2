# Every dependency is a Debian 12 package (scripts/install-deps.sh installs them).
# Nothing is vendored or downloaded.

find_package(Threads REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Ceres 2.1 REQUIRED)
find_package(Boost 1.74 REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(fmt REQUIRED)
find_package(spdlog REQUIRED)
find_package(CLI11 REQUIRED)
find_package(ZLIB REQUIRED)
find_package(SQLite3 REQUIRED)
find_package(OpenSSL REQUIRED)  # SHA-256 of tokens and uploads
# libzip's CMake config insists on its command-line tools being installed; pkg-config does not.
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBZIP REQUIRED IMPORTED_TARGET libzip)
find_package(nanoflann REQUIRED)
find_package(pugixml REQUIRED)  # the .osim document, written and (in tests) read back

# OpenVDB (bone meshes for the .osim bundle): its FindOpenVDB module wants Boost components
# the library does not need here, so it is found by hand like nifti and teem below.
find_path(OPENVDB_INCLUDE_DIR openvdb/openvdb.h REQUIRED)
find_library(OPENVDB_LIBRARY NAMES openvdb REQUIRED)
find_library(TBB_LIBRARY NAMES tbb REQUIRED)
add_library(handkin_openvdb INTERFACE IMPORTED)
target_include_directories(handkin_openvdb SYSTEM INTERFACE "${OPENVDB_INCLUDE_DIR}")
find_library(IMATH_LIBRARY NAMES Imath-3_1 Imath REQUIRED)  # OpenVDB's half floats
target_link_libraries(handkin_openvdb INTERFACE "${OPENVDB_LIBRARY}" "${TBB_LIBRARY}" "${IMATH_LIBRARY}")
find_library(MESHOPTIMIZER_LIBRARY NAMES meshoptimizer REQUIRED)  # bone mesh decimation

# libnifti2 (nifti_clib): the Debian package's CMake config points at /usr/lib instead of the
# multiarch directory, so it is found by hand. The nifti2_io.h header ships in libniftiio-dev,
# znzlib.h in libznz-dev. The library was built with zlib, so HAVE_ZLIB must be defined for
# znzlib.h to declare the same struct layout.
find_path(NIFTI_INCLUDE_DIR nifti2_io.h PATH_SUFFIXES nifti REQUIRED)
find_library(NIFTI2_LIBRARY NAMES nifti2 REQUIRED)
find_library(ZNZ_LIBRARY NAMES znz REQUIRED)
add_library(handkin_nifti INTERFACE IMPORTED)
target_include_directories(handkin_nifti SYSTEM INTERFACE "${NIFTI_INCLUDE_DIR}")
target_compile_definitions(handkin_nifti INTERFACE HAVE_ZLIB)
target_link_libraries(handkin_nifti INTERFACE "${NIFTI2_LIBRARY}" "${ZNZ_LIBRARY}" ZLIB::ZLIB m)

# libdeflate: gzip for the .nii.gz writer, three times faster than zlib at the same ratio.
find_path(LIBDEFLATE_INCLUDE_DIR libdeflate.h REQUIRED)
find_library(LIBDEFLATE_LIBRARY NAMES deflate REQUIRED)
add_library(handkin_libdeflate INTERFACE IMPORTED)
target_include_directories(handkin_libdeflate SYSTEM INTERFACE "${LIBDEFLATE_INCLUDE_DIR}")
target_link_libraries(handkin_libdeflate INTERFACE "${LIBDEFLATE_LIBRARY}")

# teem (NRRD): its CMake config expects lib/Teem-1.12.0/, the library is in /usr/lib.
find_path(TEEM_INCLUDE_DIR teem/nrrd.h REQUIRED)
find_library(TEEM_LIBRARY NAMES teem REQUIRED)
add_library(handkin_teem INTERFACE IMPORTED)
target_include_directories(handkin_teem SYSTEM INTERFACE "${TEEM_INCLUDE_DIR}")
target_link_libraries(handkin_teem INTERFACE "${TEEM_LIBRARY}")
