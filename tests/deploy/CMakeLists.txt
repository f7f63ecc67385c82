# The cluster's deployment files agree (docker/compose.yaml's "cluster"
# profile and docker/k8s/): parsed with Debian's python3-yaml, which is
# importable from /usr/bin/python3 (TOOLCHAIN.md: python3 on PATH may be
# another interpreter).
add_test(NAME deploy_files_test
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/deploy_files_test.py)
set_tests_properties(deploy_files_test PROPERTIES SKIP_RETURN_CODE 77 LABELS deploy)
