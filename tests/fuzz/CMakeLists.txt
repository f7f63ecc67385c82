# Fuzz targets (docs/security.md). With -DSEMMAP_FUZZ=ON (clang) each links
# libFuzzer, for `scripts/fuzz.sh TARGET SECONDS` and CI's short runs;
# otherwise each links replay_main.cpp. Either way ctest replays the seed
# corpus (made at test time by make_fuzz_seeds from real files) and the
# checked-in regressions/<target>/ inputs once per target.
set(SEMMAP_FUZZ_SEEDS ${CMAKE_CURRENT_BINARY_DIR}/seeds)

add_executable(make_fuzz_seeds make_fuzz_seeds.cpp)
target_include_directories(make_fuzz_seeds PRIVATE ${PROJECT_SOURCE_DIR}/tests/common)
target_link_libraries(make_fuzz_seeds PRIVATE semmap::synth semmap::forest semmap::map
  semmap::datasets semmap::persist semmap::testing)
if(SEMMAP_BUILD_SERVICE)
  target_link_libraries(make_fuzz_seeds PRIVATE semmap::proto_convert)
  target_compile_definitions(make_fuzz_seeds PRIVATE SEMMAP_FUZZ_WITH_PROTO)
endif()
semmap_warnings(make_fuzz_seeds)
semmap_test_optimization(make_fuzz_seeds)
add_test(NAME fuzz_seeds COMMAND make_fuzz_seeds ${SEMMAP_FUZZ_SEEDS})
set_tests_properties(fuzz_seeds PROPERTIES FIXTURES_SETUP fuzz_seeds LABELS fuzz)

function(semmap_add_fuzz name)
  cmake_parse_arguments(ARG "" "" "DEPS" ${ARGN})
  add_executable(${name} ${name}.cpp)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS})
  if(SEMMAP_FUZZ)
    target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  else()
    target_sources(${name} PRIVATE replay_main.cpp)
  endif()
  semmap_warnings(${name})
  set(corpora ${SEMMAP_FUZZ_SEEDS}/${name})
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${name})
    list(APPEND corpora ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${name})
  endif()
  add_test(NAME ${name}_replay COMMAND ${name} -runs=0 ${corpora})
  set_tests_properties(${name}_replay PROPERTIES FIXTURES_REQUIRED fuzz_seeds LABELS fuzz)
endfunction()

semmap_add_fuzz(fuzz_image_header DEPS semmap::camera)
semmap_add_fuzz(fuzz_forest_io DEPS semmap::forest)
semmap_add_fuzz(fuzz_map_io DEPS semmap::map)
semmap_add_fuzz(fuzz_journal DEPS semmap::persist)
semmap_add_fuzz(fuzz_datasets DEPS semmap::datasets)
if(SEMMAP_BUILD_SERVICE)
  semmap_add_fuzz(fuzz_frame DEPS semmap::proto_convert)
endif()
