parsimony_add_test(NAME parallel_test SOURCE parallel_test.cc LABEL unit
                   LIBS parsimony::scheduler)
