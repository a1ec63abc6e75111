parsimony_add_test(NAME image_stats_test SOURCE image_stats_test.cc LABEL unit LIBS parsimony::models)
parsimony_add_test(NAME compression_test SOURCE compression_test.cc LABEL quality LIBS parsimony::models TIMEOUT 600)
parsimony_add_test(NAME process_test SOURCE process_test.cc LABEL integration LIBS parsimony::models)
parsimony_add_test(NAME compression_memory_test SOURCE compression_memory_test.cc LABEL integration LIBS parsimony::models)
