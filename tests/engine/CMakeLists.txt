parsimony_add_test(NAME rng_test SOURCE rng_test.cc LABEL unit)
parsimony_add_test(NAME geometry_test SOURCE geometry_test.cc LABEL unit)
parsimony_add_test(NAME cooling_test SOURCE cooling_test.cc LABEL unit)
parsimony_add_test(NAME tempering_test SOURCE tempering_test.cc LABEL integration
                   LIBS Boost::boost)
parsimony_add_test(NAME tree_search_test SOURCE tree_search_test.cc LABEL unit)
