parsimony_add_test(NAME clipart_layer_test SOURCE layer_test.cc LABEL unit LIBS parsimony::models)
parsimony_add_test(NAME clipart_test SOURCE clipart_test.cc LABEL integration LIBS parsimony::models)
parsimony_add_test(NAME clipart_quality_test SOURCE clipart_quality_test.cc LABEL quality
                   LIBS parsimony::models parsimony::io TIMEOUT 900)
