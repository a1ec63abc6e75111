// SVG output: a small document model of what Parsimony draws (filled and
// stroked Bézier paths and polylines, solid or 2-stop linear-gradient paint,
// nested groups) and a writer for it. The model holds engine geometry; the
// models never see SVG syntax.
//
// Coordinates are pixels of the source image (x right, y down, see
// engine/geometry.h), and the document's viewBox is "0 0 width height", so a
// renderer at the image size reproduces the image pixel for pixel.
//
// Colours: the components of an Rgba are written as 8-bit sRGB values,
// round(255 * c) clamped to [0, 255], with no transfer function; that is, an
// engine colour is an image's 8-bit value divided by 255. Opacity goes to the
// matching *-opacity attribute.
#ifndef PARSIMONY_IO_SVG_H_
#define PARSIMONY_IO_SVG_H_

#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "engine/geometry.h"
#include "engine/status.h"

namespace parsimony::io {

// Paint of a fill or stroke: nothing ("none"), a solid colour, or a linear
// gradient in user space (pixels; gradientUnits="userSpaceOnUse", spread
// "pad"), interpolated as LinearGradient::At does. A gradient with p0 == p1
// is written as the solid colour `from`, which is what LinearGradient::At
// gives (SVG would paint the last stop instead).
using SvgPaint = std::variant<std::monostate, Rgba, LinearGradient>;

enum class SvgFillRule {
  kNonZero,  // fill-rule="nonzero" (the SVG default)
  kEvenOdd,  // fill-rule="evenodd" (how Layer outlines are meant)
};

enum class SvgLineCap { kButt, kRound, kSquare };
enum class SvgLineJoin { kMiter, kRound, kBevel };

struct SvgStroke {
  // Colour or gradient of the stroke; monostate means no stroke.
  SvgPaint paint = Rgba{0, 0, 0, 1};
  // Stroke width in pixels. Range: > 0.
  double width_px = 1.0;
  // stroke-linecap: how open ends are drawn.
  SvgLineCap cap = SvgLineCap::kButt;
  // stroke-linejoin: how corners are drawn.
  SvgLineJoin join = SvgLineJoin::kMiter;
};

// One <path>: any number of subpaths sharing one paint. Bézier pieces are
// written by degree as L (1), Q (2) or C (3) commands; a piece that does not
// start where the previous one ended starts a new subpath (M); closed
// subpaths end with Z. Curves come first, then polylines; the order does not
// change the rendering.
struct SvgPath {
  // id attribute; empty for none. Must be unique within the document.
  std::string id;
  // Bézier subpaths.
  std::vector<BezierPath> curves;
  // Polyline subpaths; one with fewer than 2 points is skipped.
  std::vector<Polyline> polylines;
  // Interior paint; monostate writes fill="none".
  SvgPaint fill;
  // fill-rule, used when `fill` paints.
  SvgFillRule fill_rule = SvgFillRule::kNonZero;
  // The stroke, or none.
  std::optional<SvgStroke> stroke;
  // Group opacity of the whole element (fill and stroke together). Range:
  // [0, 1].
  double opacity = 1.0;
};

struct SvgGroup;
// A child of a document or group, drawn in order (later on top).
using SvgElement = std::variant<SvgPath, SvgGroup>;

// A <g>: children drawn in order, composited together with `opacity`.
struct SvgGroup {
  // id attribute; empty for none. Must be unique within the document.
  std::string id;
  // Group opacity. Range: [0, 1].
  double opacity = 1.0;
  // Children, bottom first.
  std::vector<SvgElement> children;
};

// shape-rendering of a document, inherited by every shape: a renderer hint.
enum class SvgShapeRendering {
  kAuto,        // no attribute: the renderer's default, antialiased edges
  kCrispEdges,  // "crispEdges": no antialiasing, so that shapes tiling the
                // canvas (a triangle mesh) leave no hairline seams where
                // two partial coverages of one pixel let the background through
};

struct SvgOptions {
  // Digits after the decimal point of coordinates, widths and opacities;
  // trailing zeros are dropped. Range: 0 to 9. 3 digits are 1/1000 px,
  // far below what a renderer can show.
  int decimals = 3;

  // OK, or kInvalidArgument naming the field, its value and the rule.
  Status Check() const;
};

struct SvgDocument {
  // Size of the image in pixels; also the viewBox. Range: > 0.
  int width_px = 0;
  int height_px = 0;
  // A rectangle covering the whole canvas drawn below everything; none
  // leaves the canvas transparent.
  std::optional<Rgba> background;
  // Top-level elements, bottom first.
  std::vector<SvgElement> elements;
  // Written on the root <svg> element.
  SvgShapeRendering shape_rendering = SvgShapeRendering::kAuto;

  // OK, or kInvalidArgument describing the first offending element: a
  // non-positive size, a non-finite coordinate, a stroke width <= 0, an
  // opacity outside [0, 1], or a duplicate id.
  Status Check() const;

  // The document as a standalone UTF-8 SVG 1.1 file. Numbers are written in
  // the "C" locale whatever the process locale; ids are XML-escaped. If
  // Check() fails, the output is still well-formed XML but its content is
  // unspecified. Thread-safe (const).
  std::string ToString(const SvgOptions& options = SvgOptions()) const;
};

// A document of `curves`, each its own path with id `id_prefix` + index,
// stroked in black, `stroke_width` px wide, with round caps and joins: how
// the line-drawing commands draw their result.
SvgDocument StrokedCurves(int width, int height, const std::vector<Bezier>& curves,
                          const std::string& id_prefix, double stroke_width);
// The same with one width per curve (`stroke_widths.size() == curves.size()`).
SvgDocument StrokedCurves(int width, int height, const std::vector<Bezier>& curves,
                          const std::string& id_prefix, const std::vector<double>& stroke_widths);

// A document of `layers`, bottom first, each one path with id `id_prefix`
// + index, its outline filled (even-odd) with its gradient and no stroke:
// how the clipart command draws its result.
SvgDocument FilledLayers(int width, int height, const std::vector<Layer>& layers,
                         const std::string& id_prefix);

// Checks `options` and `document`, then writes ToString() with
// WriteFileAtomically (its errors apply).
Status WriteSvg(const std::string& path, const SvgDocument& document,
                const SvgOptions& options = SvgOptions());

namespace internal {

// `text` escaped for XML attribute values and character data: & < > " '
// become entities; control characters XML 1.0 forbids are dropped.
std::string XmlEscape(const std::string& text);

// `value` with at most `decimals` digits after the point, trailing zeros and
// a trailing point removed, "-0" written as "0"; "C" locale.
std::string FormatNumber(double value, int decimals);

}  // namespace internal
}  // namespace parsimony::io

#endif  // PARSIMONY_IO_SVG_H_
