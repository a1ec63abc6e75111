parsimony_add_test(NAME parallel_test SOURCE parallel_test.cc LABEL unit
                   LIBS parsimony::scheduler)
parsimony_add_test(NAME batch_test SOURCE batch_test.cc LABEL unit
                   LIBS parsimony::scheduler)
parsimony_add_test(NAME flags_test SOURCE flags_test.cc LABEL unit LIBS parsimony::scheduler)
# Runs the installed-to-build binary; needs it built first.
parsimony_add_test(NAME cli_test SOURCE cli_test.cc LABEL integration
                   LIBS parsimony::io nlohmann_json::nlohmann_json)
add_dependencies(cli_test parsimony)
parsimony_add_test(NAME clipart_cli_test SOURCE clipart_cli_test.cc LABEL integration
                   LIBS parsimony::io nlohmann_json::nlohmann_json)
target_compile_definitions(clipart_cli_test PRIVATE PARSIMONY_CHROMIUM="${CHROMIUM}")
add_dependencies(clipart_cli_test parsimony)
parsimony_add_test(NAME dpp_cli_test SOURCE dpp_cli_test.cc LABEL integration
                   LIBS parsimony::io nlohmann_json::nlohmann_json)
add_dependencies(dpp_cli_test parsimony)
# Files never destroyed, broken inputs never called good, errors in the
# user's words: the real binary on a corpus the test generates.
parsimony_add_test(NAME safety_test SOURCE safety_test.cc LABEL integration)
add_dependencies(safety_test parsimony)
if(PARSIMONY_SANITIZE)
  # A few cases on the sanitized build (scripts/test.sh builds it): device
  # and same-file writes, damaged JPEG / PNG / BMP decoding, flag parsing.
  add_test(NAME safety_sanitize_test COMMAND safety_test
           --gtest_filter=*DevNull*:*DevFull*:*Fifo*:*Symlink*:*OutputIsInput*:*Jpeg*:*TruncatedPng*:*TruncatedBmp*:*HexRefused*:*LambdaOutOfRange*:*HeaderAboveOpenCvLimit*)
  set_tests_properties(safety_sanitize_test PROPERTIES LABELS sanitize TIMEOUT 600
    ENVIRONMENT "ASAN_OPTIONS=detect_leaks=1:abort_on_error=1;UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1")
  # The clipart model end to end (segmentation, Ceres fits, tree search,
  # potrace) through the sanitized CLI.
  add_test(NAME clipart_cli_sanitize_test COMMAND clipart_cli_test)
  set_tests_properties(clipart_cli_sanitize_test PROPERTIES LABELS sanitize TIMEOUT 600
    ENVIRONMENT "ASAN_OPTIONS=detect_leaks=1:abort_on_error=1;UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1")
endif()
# dpp compress --bytes: the window and quality growing with the budget.
parsimony_add_test(NAME rate_control_test SOURCE rate_control_test.cc LABEL quality TIMEOUT 600)
add_dependencies(rate_control_test parsimony)
# Tiles: the facility (unit) and tiled dpp compress against untiled (quality).
parsimony_add_test(NAME tiles_test SOURCE tiles_test.cc LABEL quality TIMEOUT 600
                   LIBS parsimony::scheduler)
add_dependencies(tiles_test parsimony)
# Tiled dpp lines: clipping, joins across borders, tiled against untiled.
parsimony_add_test(NAME lines_tiles_test SOURCE lines_tiles_test.cc LABEL quality TIMEOUT 600
                   LIBS parsimony_cli)
# batch as on an archive: -j, SIGKILL and resume, the lock, time limits,
# manifests, JSON progress; the real binary on generated drawings.
parsimony_add_test(NAME batch_cli_test SOURCE batch_cli_test.cc LABEL integration TIMEOUT 600
                   LIBS parsimony::io nlohmann_json::nlohmann_json)
add_dependencies(batch_cli_test parsimony)
# `parsimony report`: real batches, their page opened in headless Chromium.
parsimony_add_test(NAME report_test SOURCE report_test.cc LABEL integration
                   LIBS parsimony_cli nlohmann_json::nlohmann_json)
target_compile_definitions(report_test PRIVATE PARSIMONY_CHROMIUM="${CHROMIUM}")
add_dependencies(report_test parsimony)
# Tiled sketch: tiled against untiled on generated drawings, any thread count.
parsimony_add_test(NAME sketch_tiles_test SOURCE sketch_tiles_test.cc LABEL quality TIMEOUT 600
                   LIBS parsimony_cli)
