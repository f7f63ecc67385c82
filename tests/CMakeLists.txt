# Test-only helpers: shared-data lookup, temp dirs, status matchers.
add_library(semmap_testing STATIC testing/test_util.cpp)
add_library(semmap::testing ALIAS semmap_testing)
target_include_directories(semmap_testing PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(semmap_testing PUBLIC semmap::core GTest::gtest)
target_compile_definitions(semmap_testing PUBLIC
  SEMMAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  SEMMAP_BINARY_DIR="${PROJECT_BINARY_DIR}")
semmap_warnings(semmap_testing)
semmap_test_optimization(semmap_testing)

# The tests' precompiled headers (cmake/SemmapPch.cmake); semmap_add_test
# picks the gRPC one for tests that link the service.
semmap_pch_donor(semmap_pch_test EXECUTABLE
  HEADERS ${SEMMAP_PCH_ENGINE_HEADERS} ${SEMMAP_PCH_TEST_HEADERS}
  DEPS GTest::gtest GTest::gmock Eigen3::Eigen opencv_core spdlog::spdlog)
if(TARGET semmap_pch_test)
  semmap_test_optimization(semmap_pch_test)
endif()
if(SEMMAP_BUILD_SERVICE)
  semmap_pch_donor(semmap_pch_grpc_test EXECUTABLE
    HEADERS ${SEMMAP_PCH_ENGINE_HEADERS} ${SEMMAP_PCH_TEST_HEADERS} ${SEMMAP_PCH_GRPC_HEADERS}
    DEPS semmap_proto GTest::gtest GTest::gmock Eigen3::Eigen opencv_core spdlog::spdlog)
  if(TARGET semmap_pch_grpc_test)
    semmap_test_optimization(semmap_pch_grpc_test)
  endif()
endif()

# One folder per unit under test; each registers its own binaries with
# semmap_add_test().
file(GLOB_RECURSE SEMMAP_TEST_LISTS CONFIGURE_DEPENDS
  ${CMAKE_CURRENT_SOURCE_DIR}/*/CMakeLists.txt)
foreach(list IN LISTS SEMMAP_TEST_LISTS)
  get_filename_component(dir ${list} DIRECTORY)
  if(NOT dir MATCHES "/testing$")
    file(RELATIVE_PATH rel ${CMAKE_CURRENT_SOURCE_DIR} ${dir})
    add_subdirectory(${rel})
  endif()
endforeach()
