#include "models/clipart/clipart.h"

#include <gtest/gtest.h>

namespace parsimony::models::clipart {
namespace {

TEST(ClipartTest, Placeholder) {}

}  // namespace
}  // namespace parsimony::models::clipart
