#include "io/svg.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <set>
#include <string>

#include <glog/logging.h>

#include "io/file_util.h"

namespace parsimony::io {
namespace internal {

std::string XmlEscape(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (const char c : text) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      case '\'':
        out += "&apos;";
        break;
      default:
        // XML 1.0 allows no C0 controls but tab, newline and carriage return,
        // not even as character references.
        if (static_cast<unsigned char>(c) < 0x20 && c != '\t' && c != '\n' &&
            c != '\r') {
          break;
        }
        out += c;
    }
  }
  return out;
}

std::string FormatNumber(double value, int decimals) {
  // std::to_chars never consults the locale (printf("%f") does, and would
  // write "1,5" under a German locale).
  char buf[400];  // enough for DBL_MAX in fixed notation
  const auto result = std::to_chars(buf, buf + sizeof(buf), value,
                                    std::chars_format::fixed, decimals);
  std::string out(buf, result.ptr);
  if (out.find('.') != std::string::npos) {
    while (out.back() == '0') out.pop_back();
    if (out.back() == '.') out.pop_back();
  }
  if (out == "-0") out = "0";
  return out;
}

}  // namespace internal

namespace {

using internal::FormatNumber;
using internal::XmlEscape;

std::string HexColor(const Rgba& c) {
  auto byte = [](double v) {
    if (!(v >= 0)) v = 0;  // also NaN
    return static_cast<int>(std::lround(std::min(v, 1.0) * 255));
  };
  char buf[8];
  std::snprintf(buf, sizeof(buf), "#%02x%02x%02x", byte(c.r), byte(c.g),
                byte(c.b));
  return buf;
}

double ClampUnit(double v) { return v >= 0 ? std::min(v, 1.0) : 0.0; }

bool IsDegenerate(const LinearGradient& g) {
  return (g.p1 - g.p0).squaredNorm() == 0;
}

// Writes the body in one pass and collects the gradients it refers to, which
// go into <defs> before the body.
class Writer {
 public:
  Writer(const SvgOptions& options, std::set<std::string> used_ids)
      : decimals_(options.decimals), used_ids_(std::move(used_ids)) {}

  std::string Num(double v) const { return FormatNumber(v, decimals_); }

  void Element(const SvgElement& element, int depth) {
    if (const auto* path = std::get_if<SvgPath>(&element)) {
      Path(*path, depth);
    } else {
      Group(std::get<SvgGroup>(element), depth);
    }
  }

  const std::string& body() const { return body_; }
  const std::string& defs() const { return defs_; }

 private:
  void Indent(int depth) { body_.append(2 * depth, ' '); }

  void Group(const SvgGroup& group, int depth) {
    Indent(depth);
    body_ += "<g";
    if (!group.id.empty()) body_ += " id=\"" + XmlEscape(group.id) + "\"";
    if (group.opacity != 1)
      body_ += " opacity=\"" + Num(ClampUnit(group.opacity)) + "\"";
    if (group.children.empty()) {
      body_ += "/>\n";
      return;
    }
    body_ += ">\n";
    for (const SvgElement& child : group.children) Element(child, depth + 1);
    Indent(depth);
    body_ += "</g>\n";
  }

  void Point(const Vec2& p) {
    d_ += ' ';
    d_ += Num(p.x());
    d_ += ' ';
    d_ += Num(p.y());
  }

  void Command(char c) {
    if (!d_.empty()) d_ += ' ';
    d_ += c;
  }

  // Path data for all subpaths of `path`.
  void PathData(const SvgPath& path) {
    d_.clear();
    for (const BezierPath& curve : path.curves) {
      if (curve.pieces.empty()) continue;
      const Vec2* end = nullptr;
      for (const Bezier& piece : curve.pieces) {
        const auto& p = piece.control_points();
        if (p.size() < 2 || p.size() > 4) continue;
        if (end == nullptr || *end != p.front()) {
          Command('M');
          Point(p.front());
        }
        Command(p.size() == 2 ? 'L' : p.size() == 3 ? 'Q' : 'C');
        for (size_t i = 1; i < p.size(); ++i) Point(p[i]);
        end = &p.back();
      }
      if (curve.closed && end != nullptr) Command('Z');
    }
    for (const Polyline& line : path.polylines) {
      if (line.points.size() < 2) continue;
      Command('M');
      Point(line.points.front());
      Command('L');
      for (size_t i = 1; i < line.points.size(); ++i) Point(line.points[i]);
      if (line.closed) Command('Z');
    }
  }

  // Returns the attribute value for `paint`: "none", "#rrggbb" (with its
  // opacity in *opacity) or "url(#id)" of a gradient added to <defs>.
  std::string Paint(const SvgPaint& paint, double* opacity) {
    *opacity = 1;
    if (std::holds_alternative<std::monostate>(paint)) return "none";
    if (const auto* color = std::get_if<Rgba>(&paint)) {
      *opacity = ClampUnit(color->a);
      return HexColor(*color);
    }
    const auto& gradient = std::get<LinearGradient>(paint);
    if (IsDegenerate(gradient)) {
      *opacity = ClampUnit(gradient.from.a);
      return HexColor(gradient.from);
    }
    const std::string id = NewGradientId();
    defs_ += "    <linearGradient id=\"" + id +
             "\" gradientUnits=\"userSpaceOnUse\" x1=\"" +
             Num(gradient.p0.x()) + "\" y1=\"" + Num(gradient.p0.y()) +
             "\" x2=\"" + Num(gradient.p1.x()) + "\" y2=\"" +
             Num(gradient.p1.y()) + "\">\n";
    for (const auto& [offset, color] :
         {std::pair{0, gradient.from}, std::pair{1, gradient.to}}) {
      defs_ += "      <stop offset=\"" + std::to_string(offset) +
               "\" stop-color=\"" + HexColor(color) + "\" stop-opacity=\"" +
               Num(ClampUnit(color.a)) + "\"/>\n";
    }
    defs_ += "    </linearGradient>\n";
    return "url(#" + id + ")";
  }

  std::string NewGradientId() {
    std::string id;
    do {
      id = "gradient-" + std::to_string(next_gradient_++);
    } while (used_ids_.count(id) > 0);
    used_ids_.insert(id);
    return id;
  }

  void Path(const SvgPath& path, int depth) {
    PathData(path);
    Indent(depth);
    body_ += "<path";
    if (!path.id.empty()) body_ += " id=\"" + XmlEscape(path.id) + "\"";
    body_ += " d=\"" + d_ + "\"";
    double opacity;
    const std::string fill = Paint(path.fill, &opacity);
    body_ += " fill=\"" + fill + "\"";
    if (fill != "none") {
      if (opacity != 1) body_ += " fill-opacity=\"" + Num(opacity) + "\"";
      if (path.fill_rule == SvgFillRule::kEvenOdd)
        body_ += " fill-rule=\"evenodd\"";
    }
    if (path.stroke &&
        !std::holds_alternative<std::monostate>(path.stroke->paint)) {
      const SvgStroke& s = *path.stroke;
      body_ += " stroke=\"" + Paint(s.paint, &opacity) + "\"";
      if (opacity != 1) body_ += " stroke-opacity=\"" + Num(opacity) + "\"";
      body_ += " stroke-width=\"" + Num(s.width_px) + "\"";
      if (s.cap == SvgLineCap::kRound) body_ += " stroke-linecap=\"round\"";
      if (s.cap == SvgLineCap::kSquare) body_ += " stroke-linecap=\"square\"";
      if (s.join == SvgLineJoin::kRound) body_ += " stroke-linejoin=\"round\"";
      if (s.join == SvgLineJoin::kBevel) body_ += " stroke-linejoin=\"bevel\"";
    }
    if (path.opacity != 1)
      body_ += " opacity=\"" + Num(ClampUnit(path.opacity)) + "\"";
    body_ += "/>\n";
  }

  int decimals_;
  std::set<std::string> used_ids_;
  int next_gradient_ = 0;
  std::string d_;  // path data of the path being written
  std::string body_;
  std::string defs_;
};

// Validation of one element tree; `where` names the element for messages,
// e.g. "SvgDocument.elements[2].children[0]".
class Checker {
 public:
  Status Element(const SvgElement& element, const std::string& where) {
    if (const auto* path = std::get_if<SvgPath>(&element))
      return Path(*path, where);
    const auto& group = std::get<SvgGroup>(element);
    PARSIMONY_RETURN_IF_ERROR(Id(group.id, where));
    PARSIMONY_RETURN_IF_ERROR(Opacity(group.opacity, where + ".opacity"));
    for (size_t i = 0; i < group.children.size(); ++i) {
      PARSIMONY_RETURN_IF_ERROR(Element(
          group.children[i], where + ".children[" + std::to_string(i) + "]"));
    }
    return Status::Ok();
  }

 private:
  Status Id(const std::string& id, const std::string& where) {
    if (id.empty()) return Status::Ok();
    if (!ids_.insert(id).second) {
      return InvalidArgument(where + ".id = " + internal::QuotePath(id) +
                             " is invalid: ids must be unique in a document");
    }
    return Status::Ok();
  }

  static Status Opacity(double v, const std::string& where) {
    if (v >= 0 && v <= 1) return Status::Ok();
    return InvalidArgument(where + " = " + std::to_string(v) +
                           " is invalid: it must be in [0, 1]");
  }

  static Status Finite(const Vec2& p, const std::string& where) {
    if (std::isfinite(p.x()) && std::isfinite(p.y())) return Status::Ok();
    return InvalidArgument(where + " = (" + std::to_string(p.x()) + ", " +
                           std::to_string(p.y()) +
                           ") is invalid: coordinates must be finite");
  }

  static Status Color(const Rgba& c, const std::string& where) {
    for (const double v : {c.r, c.g, c.b, c.a}) {
      if (!(v >= 0 && v <= 1)) {
        return InvalidArgument(
            where + " has a component " + std::to_string(v) +
            ", which is invalid: components must be in [0, 1]");
      }
    }
    return Status::Ok();
  }

  static Status Paint(const SvgPaint& paint, const std::string& where) {
    if (const auto* c = std::get_if<Rgba>(&paint)) return Color(*c, where);
    if (const auto* g = std::get_if<LinearGradient>(&paint)) {
      PARSIMONY_RETURN_IF_ERROR(Finite(g->p0, where + ".p0"));
      PARSIMONY_RETURN_IF_ERROR(Finite(g->p1, where + ".p1"));
      PARSIMONY_RETURN_IF_ERROR(Color(g->from, where + ".from"));
      PARSIMONY_RETURN_IF_ERROR(Color(g->to, where + ".to"));
    }
    return Status::Ok();
  }

  Status Path(const SvgPath& path, const std::string& where) {
    PARSIMONY_RETURN_IF_ERROR(Id(path.id, where));
    PARSIMONY_RETURN_IF_ERROR(Opacity(path.opacity, where + ".opacity"));
    PARSIMONY_RETURN_IF_ERROR(Paint(path.fill, where + ".fill"));
    if (path.stroke) {
      const double w = path.stroke->width_px;
      if (!(std::isfinite(w) && w > 0)) {
        return InvalidArgument(where +
                               ".stroke.width_px = " + std::to_string(w) +
                               " is invalid: it must be > 0");
      }
      PARSIMONY_RETURN_IF_ERROR(
          Paint(path.stroke->paint, where + ".stroke.paint"));
    }
    for (size_t i = 0; i < path.curves.size(); ++i) {
      const auto& pieces = path.curves[i].pieces;
      for (size_t j = 0; j < pieces.size(); ++j) {
        const auto& points = pieces[j].control_points();
        const std::string at = where + ".curves[" + std::to_string(i) +
                               "].pieces[" + std::to_string(j) + "]";
        if (points.size() < 2 || points.size() > 4) {
          return InvalidArgument(
              at + " has " + std::to_string(points.size()) +
              " control points, which is invalid: it must have 2 to 4");
        }
        for (const Vec2& p : points) PARSIMONY_RETURN_IF_ERROR(Finite(p, at));
      }
    }
    for (size_t i = 0; i < path.polylines.size(); ++i) {
      for (const Vec2& p : path.polylines[i].points) {
        PARSIMONY_RETURN_IF_ERROR(
            Finite(p, where + ".polylines[" + std::to_string(i) + "]"));
      }
    }
    return Status::Ok();
  }

  std::set<std::string> ids_;
};

// Ids of the document, for gradient ids that cannot collide with them;
// collected without validation so that ToString works on any document.
void CollectIds(const SvgElement& element, std::set<std::string>* ids) {
  if (const auto* path = std::get_if<SvgPath>(&element)) {
    ids->insert(path->id);
    return;
  }
  const auto& group = std::get<SvgGroup>(element);
  ids->insert(group.id);
  for (const SvgElement& child : group.children) CollectIds(child, ids);
}

}  // namespace

Status SvgOptions::Check() const {
  if (decimals < 0 || decimals > 9) {
    return InvalidArgument("SvgOptions.decimals = " + std::to_string(decimals) +
                           " is invalid: it must be in [0, 9]");
  }
  return Status::Ok();
}

Status SvgDocument::Check() const {
  if (width_px <= 0 || height_px <= 0) {
    return InvalidArgument("SvgDocument size " + std::to_string(width_px) +
                           " x " + std::to_string(height_px) +
                           " is invalid: width_px and height_px must be > 0");
  }
  if (background) {
    for (const double v :
         {background->r, background->g, background->b, background->a}) {
      if (!(v >= 0 && v <= 1)) {
        return InvalidArgument(
            "SvgDocument.background has a component " + std::to_string(v) +
            ", which is invalid: components must be in [0, 1]");
      }
    }
  }
  Checker checker;
  for (size_t i = 0; i < elements.size(); ++i) {
    PARSIMONY_RETURN_IF_ERROR(checker.Element(
        elements[i], "SvgDocument.elements[" + std::to_string(i) + "]"));
  }
  return Status::Ok();
}

std::string SvgDocument::ToString(const SvgOptions& options) const {
  SvgOptions safe = options;
  safe.decimals = std::clamp(options.decimals, 0, 9);
  std::set<std::string> ids;
  for (const SvgElement& element : elements) CollectIds(element, &ids);
  Writer writer(safe, std::move(ids));
  for (const SvgElement& element : elements) writer.Element(element, 1);

  const std::string w = std::to_string(width_px);
  const std::string h = std::to_string(height_px);
  std::string out = "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n";
  out += "<svg xmlns=\"http://www.w3.org/2000/svg\" version=\"1.1\" width=\"" +
         w + "\" height=\"" + h + "\" viewBox=\"0 0 " + w + " " + h + "\"";
  if (shape_rendering == SvgShapeRendering::kCrispEdges)
    out += " shape-rendering=\"crispEdges\"";
  out += ">\n";
  if (!writer.defs().empty())
    out += "  <defs>\n" + writer.defs() + "  </defs>\n";
  if (background) {
    out += "  <rect x=\"0\" y=\"0\" width=\"" + w + "\" height=\"" + h +
           "\" fill=\"" + HexColor(*background) + "\"";
    if (background->a != 1) {
      out += " fill-opacity=\"" + writer.Num(ClampUnit(background->a)) + "\"";
    }
    out += "/>\n";
  }
  out += writer.body();
  out += "</svg>\n";
  return out;
}

SvgDocument StrokedCurves(int width, int height, const std::vector<Bezier>& curves,
                          const std::string& id_prefix, double stroke_width) {
  return StrokedCurves(width, height, curves, id_prefix,
                       std::vector<double>(curves.size(), stroke_width));
}

SvgDocument StrokedCurves(int width, int height, const std::vector<Bezier>& curves,
                          const std::string& id_prefix, const std::vector<double>& stroke_widths) {
  CHECK_EQ(stroke_widths.size(), curves.size());
  SvgDocument doc;
  doc.width_px = width;
  doc.height_px = height;
  for (size_t i = 0; i < curves.size(); ++i) {
    SvgPath path;
    path.id = id_prefix + std::to_string(i);
    path.curves.push_back(BezierPath{{curves[i]}, false});
    SvgStroke stroke;
    stroke.width_px = stroke_widths[i];
    stroke.cap = SvgLineCap::kRound;
    stroke.join = SvgLineJoin::kRound;
    path.stroke = stroke;
    doc.elements.push_back(path);
  }
  return doc;
}

SvgDocument FilledLayers(int width, int height, const std::vector<Layer>& layers,
                         const std::string& id_prefix) {
  SvgDocument doc;
  doc.width_px = width;
  doc.height_px = height;
  for (size_t i = 0; i < layers.size(); ++i) {
    SvgPath path;
    path.id = id_prefix + std::to_string(i);
    path.curves = layers[i].outline;
    path.fill = layers[i].fill;
    path.fill_rule = SvgFillRule::kEvenOdd;
    path.stroke.reset();
    doc.elements.push_back(path);
  }
  return doc;
}

Status WriteSvg(const std::string& path, const SvgDocument& document,
                const SvgOptions& options) {
  PARSIMONY_RETURN_IF_ERROR(options.Check());
  const Status valid = document.Check();
  if (!valid.ok()) {
    return Status(valid.code(), "cannot write SVG " +
                                    internal::QuotePath(path) + ": " +
                                    valid.message());
  }
  return WriteFileAtomically(path, document.ToString(options));
}

}  // namespace parsimony::io
