parsimony_add_test(NAME fit_test SOURCE fit_test.cc LABEL unit LIBS parsimony::models)
parsimony_add_test(NAME hypergraph_test SOURCE hypergraph_test.cc LABEL unit LIBS parsimony::models)
parsimony_add_test(NAME sketch_test SOURCE sketch_test.cc LABEL integration LIBS parsimony::models)
parsimony_add_test(NAME sketch_quality_test SOURCE sketch_quality_test.cc LABEL quality
                   LIBS parsimony::models TIMEOUT 900)
parsimony_add_test(NAME skeleton_test SOURCE skeleton_test.cc LABEL unit LIBS parsimony::models)
parsimony_add_test(NAME graph_test SOURCE graph_test.cc LABEL unit LIBS parsimony::models)
