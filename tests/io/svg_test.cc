#include "io/svg.h"

#include <gtest/gtest.h>

#include <clocale>
#include <cmath>
#include <filesystem>
#include <limits>
#include <string>

#include "io/file_util.h"
#include "tests/io/temp_dir.h"

namespace parsimony::io {
namespace {

using internal::FormatNumber;
using internal::XmlEscape;

// Value of attribute `name` of the first element that has it.
std::string Attribute(const std::string& svg, const std::string& name) {
  const std::string key = " " + name + "=\"";
  const size_t start = svg.find(key);
  if (start == std::string::npos) return "<absent>";
  const size_t value = start + key.size();
  return svg.substr(value, svg.find('"', value) - value);
}

SvgDocument OnePath(SvgPath path) {
  SvgDocument doc;
  doc.width_px = 100;
  doc.height_px = 50;
  doc.elements.push_back(std::move(path));
  return doc;
}

TEST(SvgOptionsTest, DefaultsAreValid) {
  EXPECT_TRUE(SvgOptions().Check().ok());
}

TEST(SvgOptionsTest, DecimalsOutOfRange) {
  SvgOptions options;
  options.decimals = 10;
  const Status status = options.Check();
  EXPECT_EQ(status.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(status.message().find("SvgOptions.decimals = 10"),
            std::string::npos);
}

TEST(FormatNumberTest, TrimsAndRounds) {
  EXPECT_EQ(FormatNumber(1.5, 3), "1.5");
  EXPECT_EQ(FormatNumber(2.0, 3), "2");
  EXPECT_EQ(FormatNumber(100, 3), "100");
  EXPECT_EQ(FormatNumber(1.0 / 3, 3), "0.333");
  EXPECT_EQ(FormatNumber(2.0 / 3, 3), "0.667");
  EXPECT_EQ(FormatNumber(-0.0001, 3), "0");
  EXPECT_EQ(FormatNumber(-12.25, 1),
            "-12.2");  // ties to even on the binary value
  EXPECT_EQ(FormatNumber(7.6, 0), "8");
  EXPECT_EQ(FormatNumber(123456.789, 3), "123456.789");
}

TEST(FormatNumberTest, IgnoresTheProcessLocale) {
  const char* set = nullptr;
  for (const char* name :
       {"de_DE.UTF-8", "de_DE.utf8", "fr_FR.UTF-8", "C.UTF-8"}) {
    set = std::setlocale(LC_ALL, name);
    if (set != nullptr && std::string(name).rfind("C.", 0) != 0) break;
  }
  EXPECT_EQ(FormatNumber(1.5, 3), "1.5");
  std::setlocale(LC_ALL, "C");
}

TEST(XmlEscapeTest, EscapesMarkupAndDropsControlCharacters) {
  EXPECT_EQ(XmlEscape("a<b>&\"c'"), "a&lt;b&gt;&amp;&quot;c&apos;");
  EXPECT_EQ(XmlEscape(std::string("x\x01y\tz", 5)), "xy\tz");
  EXPECT_EQ(XmlEscape("plain-id_1"), "plain-id_1");
}

TEST(SvgDocumentTest, HeaderHasSizeAndViewBox) {
  SvgDocument doc;
  doc.width_px = 200;
  doc.height_px = 150;
  doc.background = Rgba{1, 1, 1, 1};
  const std::string svg = doc.ToString();
  EXPECT_EQ(svg.rfind("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n", 0), 0u);
  EXPECT_NE(svg.find("xmlns=\"http://www.w3.org/2000/svg\""),
            std::string::npos);
  EXPECT_EQ(Attribute(svg, "width"), "200");
  EXPECT_EQ(Attribute(svg, "height"), "150");
  EXPECT_EQ(Attribute(svg, "viewBox"), "0 0 200 150");
  EXPECT_NE(svg.find("<rect x=\"0\" y=\"0\" width=\"200\" height=\"150\" "
                     "fill=\"#ffffff\"/>"),
            std::string::npos)
      << svg;
  EXPECT_EQ(svg.substr(svg.size() - 7), "</svg>\n");
}

TEST(SvgDocumentTest, PathCommandsFollowTheDegree) {
  BezierPath curve;
  curve.pieces.push_back(Bezier({Vec2(0, 0), Vec2(10, 0)}));
  curve.pieces.push_back(Bezier({Vec2(10, 0), Vec2(15, 5), Vec2(20, 0)}));
  curve.pieces.push_back(
      Bezier({Vec2(20, 0), Vec2(25, 5), Vec2(30, 5), Vec2(1.0 / 3, 10)}));
  curve.closed = true;
  SvgPath path;
  path.curves.push_back(curve);
  path.fill = Rgba{1, 0, 0, 1};
  const std::string svg = OnePath(path).ToString();
  EXPECT_EQ(Attribute(svg, "d"),
            "M 0 0 L 10 0 Q 15 5 20 0 C 25 5 30 5 0.333 10 Z");
  EXPECT_NE(svg.find(" Q "), std::string::npos);
  EXPECT_NE(svg.find(" C "), std::string::npos);
  EXPECT_EQ(Attribute(svg, "fill"), "#ff0000");
  EXPECT_EQ(Attribute(svg, "fill-opacity"), "<absent>");
  EXPECT_EQ(Attribute(svg, "stroke"), "<absent>");
}

TEST(SvgDocumentTest, GapsStartNewSubpathsAndPolylinesFollow) {
  BezierPath curve;
  curve.pieces.push_back(Bezier({Vec2(0, 0), Vec2(10, 0)}));
  curve.pieces.push_back(Bezier({Vec2(20, 0), Vec2(30, 0)}));  // does not join
  SvgPath path;
  path.curves.push_back(curve);
  path.polylines.push_back(
      Polyline{{Vec2(1, 1), Vec2(2, 1), Vec2(2, 2)}, true});
  path.polylines.push_back(
      Polyline{{Vec2(5, 5)}, false});  // too short: skipped
  path.fill_rule = SvgFillRule::kEvenOdd;
  path.fill = Rgba{0, 0.5, 1, 0.25};
  const std::string svg = OnePath(path).ToString();
  EXPECT_EQ(Attribute(svg, "d"),
            "M 0 0 L 10 0 M 20 0 L 30 0 M 1 1 L 2 1 2 2 Z");
  EXPECT_EQ(Attribute(svg, "fill"), "#0080ff");
  EXPECT_EQ(Attribute(svg, "fill-opacity"), "0.25");
  EXPECT_EQ(Attribute(svg, "fill-rule"), "evenodd");
}

TEST(SvgDocumentTest, StrokeAttributes) {
  SvgPath path;
  path.polylines.push_back(Polyline{{Vec2(0, 0), Vec2(10, 10)}, false});
  SvgStroke stroke;
  stroke.paint = Rgba{0, 0, 0, 0.5};
  stroke.width_px = 2.5;
  stroke.cap = SvgLineCap::kRound;
  stroke.join = SvgLineJoin::kBevel;
  path.stroke = stroke;
  path.opacity = 0.75;
  const std::string svg = OnePath(path).ToString();
  EXPECT_EQ(Attribute(svg, "fill"), "none");
  EXPECT_EQ(Attribute(svg, "stroke"), "#000000");
  EXPECT_EQ(Attribute(svg, "stroke-opacity"), "0.5");
  EXPECT_EQ(Attribute(svg, "stroke-width"), "2.5");
  EXPECT_EQ(Attribute(svg, "stroke-linecap"), "round");
  EXPECT_EQ(Attribute(svg, "stroke-linejoin"), "bevel");
  EXPECT_EQ(Attribute(svg, "opacity"), "0.75");
}

TEST(SvgDocumentTest, LinearGradientInUserSpace) {
  LinearGradient gradient;
  gradient.p0 = Vec2(20, 0);
  gradient.p1 = Vec2(180, 0);
  gradient.from = Rgba{1, 0, 0, 1};
  gradient.to = Rgba{0, 0, 1, 0.5};
  SvgPath path;
  path.id = "gradient-0";  // collides with the writer's first choice
  path.polylines.push_back(
      Polyline{{Vec2(20, 20), Vec2(180, 20), Vec2(180, 130)}, true});
  path.fill = gradient;
  const std::string svg = OnePath(path).ToString();
  EXPECT_NE(svg.find("<defs>"), std::string::npos);
  EXPECT_NE(
      svg.find(
          "<linearGradient id=\"gradient-1\" gradientUnits=\"userSpaceOnUse\" "
          "x1=\"20\" y1=\"0\" x2=\"180\" y2=\"0\">"),
      std::string::npos)
      << svg;
  EXPECT_NE(
      svg.find(
          "<stop offset=\"0\" stop-color=\"#ff0000\" stop-opacity=\"1\"/>"),
      std::string::npos);
  EXPECT_NE(
      svg.find(
          "<stop offset=\"1\" stop-color=\"#0000ff\" stop-opacity=\"0.5\"/>"),
      std::string::npos);
  EXPECT_NE(svg.find("fill=\"url(#gradient-1)\""), std::string::npos);
  EXPECT_TRUE(OnePath(path).Check().ok());
}

TEST(SvgDocumentTest, DegenerateGradientIsItsStartColour) {
  LinearGradient gradient;
  gradient.p0 = gradient.p1 = Vec2(5, 5);
  gradient.from = Rgba{0, 1, 0, 0.5};
  gradient.to = Rgba{0, 0, 1, 1};
  SvgPath path;
  path.polylines.push_back(
      Polyline{{Vec2(0, 0), Vec2(10, 0), Vec2(10, 10)}, true});
  path.fill = gradient;
  const std::string svg = OnePath(path).ToString();
  EXPECT_EQ(svg.find("linearGradient"), std::string::npos);
  EXPECT_EQ(Attribute(svg, "fill"), "#00ff00");
  EXPECT_EQ(Attribute(svg, "fill-opacity"), "0.5");
}

TEST(SvgDocumentTest, GroupsNestAndIdsAreEscaped) {
  SvgPath path;
  path.id = "p<1>&\"q\"";
  path.polylines.push_back(Polyline{{Vec2(0, 0), Vec2(1, 1)}, false});
  SvgGroup inner;
  inner.id = "inner";
  inner.children.push_back(path);
  SvgGroup outer;
  outer.id = "outer";
  outer.opacity = 0.5;
  outer.children.push_back(inner);
  outer.children.push_back(SvgGroup{"empty", 1.0, {}});
  SvgDocument doc;
  doc.width_px = doc.height_px = 10;
  doc.elements.push_back(outer);
  const std::string svg = doc.ToString();
  const size_t o = svg.find("  <g id=\"outer\" opacity=\"0.5\">\n");
  const size_t i = svg.find("    <g id=\"inner\">\n");
  const size_t p = svg.find("      <path id=\"p&lt;1&gt;&amp;&quot;q&quot;\"");
  const size_t e = svg.find("    <g id=\"empty\"/>\n");
  ASSERT_NE(o, std::string::npos) << svg;
  ASSERT_NE(i, std::string::npos) << svg;
  ASSERT_NE(p, std::string::npos) << svg;
  ASSERT_NE(e, std::string::npos) << svg;
  EXPECT_LT(o, i);
  EXPECT_LT(i, p);
  EXPECT_LT(p, e);
  EXPECT_TRUE(doc.Check().ok());
}

TEST(SvgDocumentTest, CheckRejectsBrokenDocuments) {
  SvgPath good;
  good.polylines.push_back(Polyline{{Vec2(0, 0), Vec2(1, 1)}, false});
  EXPECT_TRUE(OnePath(good).Check().ok());

  SvgDocument empty;
  EXPECT_EQ(empty.Check().code(), StatusCode::kInvalidArgument);

  SvgPath nan = good;
  nan.polylines[0].points[1].x() = std::numeric_limits<double>::quiet_NaN();
  Status status = OnePath(nan).Check();
  EXPECT_EQ(status.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(status.message().find("SvgDocument.elements[0].polylines[0]"),
            std::string::npos)
      << status.message();

  SvgPath thin = good;
  thin.stroke = SvgStroke{};
  thin.stroke->width_px = 0;
  status = OnePath(thin).Check();
  EXPECT_NE(status.message().find("stroke.width_px = 0"), std::string::npos)
      << status.message();

  SvgPath opaque = good;
  opaque.opacity = 1.5;
  EXPECT_EQ(OnePath(opaque).Check().code(), StatusCode::kInvalidArgument);

  SvgPath colour = good;
  colour.fill = Rgba{2, 0, 0, 1};
  EXPECT_EQ(OnePath(colour).Check().code(), StatusCode::kInvalidArgument);

  SvgDocument duplicate = OnePath(good);
  duplicate.elements.push_back(good);
  std::get<SvgPath>(duplicate.elements[0]).id = "same";
  std::get<SvgPath>(duplicate.elements[1]).id = "same";
  status = duplicate.Check();
  EXPECT_NE(status.message().find("SvgDocument.elements[1].id"),
            std::string::npos)
      << status.message();
}

TEST(WriteSvgTest, WritesAtomically) {
  TempDir dir;
  SvgPath path;
  path.polylines.push_back(Polyline{{Vec2(0, 0), Vec2(1, 1)}, false});
  const SvgDocument doc = OnePath(path);
  const std::string file = dir.File("out.svg");
  ASSERT_TRUE(WriteSvg(file, doc).ok());
  const StatusOr<std::string> read = ReadFile(file);
  ASSERT_TRUE(read.ok());
  EXPECT_EQ(*read, doc.ToString());
  for (const auto& entry : std::filesystem::directory_iterator(dir.path())) {
    EXPECT_EQ(entry.path().filename(), "out.svg");
  }
}

TEST(WriteSvgTest, Errors) {
  TempDir dir;
  SvgDocument invalid;
  const std::string file = dir.File("invalid.svg");
  Status status = WriteSvg(file, invalid);
  EXPECT_EQ(status.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(status.message().find(file), std::string::npos) << status.message();
  EXPECT_FALSE(std::filesystem::exists(file));

  SvgDocument valid;
  valid.width_px = valid.height_px = 1;
  const std::string unwritable = dir.File("missing-dir/out.svg");
  status = WriteSvg(unwritable, valid);
  EXPECT_EQ(status.code(), StatusCode::kNotFound) << status.ToString();
  EXPECT_NE(status.message().find(unwritable), std::string::npos)
      << status.message();
  EXPECT_EQ(status.message().find('\n'), std::string::npos);
}

}  // namespace
}  // namespace parsimony::io
