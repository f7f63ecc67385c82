# The engine, one library per pipeline stage. Dependency order:
#   core <- camera <- datasets <- synth
#   camera <- forest (features, training, labelling, evaluation)
#   map <- persist (journal, snapshots and restore of sessions)
#   camera <- map (the only module that sees OctoMap; SHARED so the
#                 custom tree's static registration is never dropped)
#   datasets, eval, map <- annotate (SPEC §7 annotation tool, no GUI)
#   forest, map <- mapper (the label->fuse path every front end calls)
# The libraries' precompiled headers (cmake/SemmapPch.cmake).
semmap_pch_donor(semmap_pch_lib OBJECT HEADERS ${SEMMAP_PCH_ENGINE_HEADERS}
  DEPS Eigen3::Eigen opencv_core spdlog::spdlog)
set(SEMMAP_ENGINE_MODULES core camera datasets eval synth forest map mapper persist annotate)
foreach(module IN LISTS SEMMAP_ENGINE_MODULES)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/src/${module}/CMakeLists.txt)
    add_subdirectory(src/${module})
  endif()
endforeach()
