parsimony_add_test(NAME parallel_test SOURCE parallel_test.cc LABEL unit
                   LIBS parsimony::scheduler)
parsimony_add_test(NAME batch_test SOURCE batch_test.cc LABEL unit
                   LIBS parsimony::scheduler)
# Runs the installed-to-build binary; needs it built first.
parsimony_add_test(NAME cli_test SOURCE cli_test.cc LABEL integration
                   LIBS parsimony::io nlohmann_json::nlohmann_json)
add_dependencies(cli_test parsimony)
parsimony_add_test(NAME dpp_cli_test SOURCE dpp_cli_test.cc LABEL integration
                   LIBS parsimony::io nlohmann_json::nlohmann_json)
add_dependencies(dpp_cli_test parsimony)
