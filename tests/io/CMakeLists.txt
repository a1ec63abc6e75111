parsimony_add_test(NAME file_util_test SOURCE file_util_test.cc LABEL unit LIBS parsimony::io)
parsimony_add_test(NAME image_test SOURCE image_test.cc LABEL unit LIBS parsimony::io)
parsimony_add_test(NAME json_report_test SOURCE json_report_test.cc LABEL unit LIBS parsimony::io)
parsimony_add_test(NAME svg_test SOURCE svg_test.cc LABEL unit LIBS parsimony::io)
# Renders an SVG with rsvg-convert and compares it with an analytic raster.
parsimony_add_test(NAME svg_render_test SOURCE svg_render_test.cc LABEL integration
                   LIBS parsimony::io TIMEOUT 60)
parsimony_add_test(NAME constraints_test SOURCE constraints_test.cc LABEL unit LIBS parsimony::io)
parsimony_add_test(NAME dpp_format_test SOURCE dpp_format_test.cc LABEL unit LIBS parsimony::io)
parsimony_add_test(NAME image_metrics_test SOURCE image_metrics_test.cc LABEL unit LIBS parsimony::io)
parsimony_add_test(NAME dpp_residual_test SOURCE dpp_residual_test.cc LABEL unit LIBS parsimony::io)
