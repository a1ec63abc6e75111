parsimony_add_test(NAME image_stats_test SOURCE image_stats_test.cc LABEL unit LIBS parsimony::models)
