# toppbench's binding of the C++ toppra library: built by `make install` where a C++ compiler is
# (pip install --no-build-isolation methods/toppra_cpp/binding), against the cmeel packages of the
# same environment (cmeel-toppra, cmeel-eigen, and the pin wheel's Pinocchio headers).
cmake_minimum_required(VERSION 3.18)
project(toppbench_toppra_cpp LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(Python 3.10 COMPONENTS Interpreter Development.Module REQUIRED)
execute_process(COMMAND "${Python_EXECUTABLE}" -c "import sysconfig; print(sysconfig.get_paths()['purelib'])"
                OUTPUT_VARIABLE SITE_PACKAGES OUTPUT_STRIP_TRAILING_WHITESPACE COMMAND_ERROR_IS_FATAL ANY)
set(CMEEL_PREFIX "${SITE_PACKAGES}/cmeel.prefix")
list(APPEND CMAKE_PREFIX_PATH "${CMEEL_PREFIX}")
execute_process(COMMAND "${Python_EXECUTABLE}" -m nanobind --cmake_dir
                OUTPUT_VARIABLE nanobind_ROOT OUTPUT_STRIP_TRAILING_WHITESPACE COMMAND_ERROR_IS_FATAL ANY)

find_package(nanobind CONFIG REQUIRED)
find_package(Eigen3 REQUIRED)
find_package(toppra REQUIRED)
if(NOT EXISTS "${CMEEL_PREFIX}/include/pinocchio/algorithm/rnea.hpp")
  message(FATAL_ERROR "Pinocchio's C++ headers not found under ${CMEEL_PREFIX} (they come with the pin wheel)")
endif()

# NOMINSIZE: nanobind would build with -Os; the RNEA and toppra templates instantiated here are the timed code.
nanobind_add_module(_core NB_STATIC NOMINSIZE src/binding.cpp)
# Pinocchio header-only (its templates instantiated here), with the Boost limits its CMake target sets.
# shim/: the header names toppra 0.6.8 includes, for Pinocchio 4's layout (see shim/pinocchio/multibody/).
target_include_directories(_core PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}/shim" "${CMEEL_PREFIX}/include"
                           "${CMEEL_PREFIX}/include/urdfdom_headers")
target_compile_definitions(_core PRIVATE BOOST_MPL_LIMIT_LIST_SIZE=30 BOOST_MPL_LIMIT_VECTOR_SIZE=30
                           BOOST_MPL_CFG_NO_PREPROCESSED_HEADERS BOOST_FUSION_INVOKE_MAX_ARITY=12)
target_link_libraries(_core PRIVATE toppra::toppra Eigen3::Eigen)
# libtoppra.so is found beside the module's package, in the environment's cmeel prefix.
set_target_properties(_core PROPERTIES INSTALL_RPATH "$ORIGIN/../cmeel.prefix/lib" BUILD_WITH_INSTALL_RPATH ON)
install(TARGETS _core LIBRARY DESTINATION toppbench_toppra_cpp)
