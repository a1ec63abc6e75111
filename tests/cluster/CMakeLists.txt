# A real single-node Slurm cluster, started by the test itself (root,
# slurm-wlm and munge: scripts/setup.sh installs them), runs a sharded batch
# through scripts/slurm/submit.sh. It fails, never skips, where Slurm cannot
# start: `ctest -LE cluster` leaves it out.
add_test(NAME slurm_test
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/slurm_test.sh
                 $<TARGET_FILE:parsimony> $<TARGET_FILE:parsimony_make_drawing>)
set_tests_properties(slurm_test PROPERTIES LABELS cluster TIMEOUT 600)
