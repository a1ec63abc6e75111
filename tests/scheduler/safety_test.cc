// What a user who runs parsimony over an archive, overnight, as root, must
// be able to count on: no file is destroyed (devices, FIFOs, links, inputs),
// a broken input is never called good, every path is checked before any
// work, and every error is one line in the words of the command line.
//
// Table-driven: each case is a command line (with {d} for a fresh directory
// holding the corpus below, generated here), the exit code, words stderr
// must and must not hold, and what the files look like afterwards. Every
// case also checks what no message may ever contain (library noise, struct
// field names, "1.000000"). The `sanitize` label runs a few cases on the
// ASan/UBSan build (scripts/test.sh), through --gtest_filter.
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "tests/scheduler/run_parsimony.h"
#include "tests/support/drawings.h"

namespace parsimony::scheduler {
namespace {

namespace fs = std::filesystem;

enum class State {
  kUnchanged,   // the same bytes as before the command
  kAbsent,      // nothing there
  kSvg,         // a complete SVG document
  kCharDevice,  // still a character device
  kFifo,        // still a FIFO
  kSymlink,     // still a symbolic link
  kKeptThenSvg, // "kept\n" (written before the command), then a whole SVG
};

struct FileCheck {
  std::string path;  // with {d}
  State state;
};

struct Case {
  std::string name;
  std::string args;  // shell words, {d} the case's directory
  int code;
  std::vector<std::string> err_has;
  std::vector<std::string> err_lacks = {};
  std::vector<FileCheck> files = {};
  int err_lines = 1;            // lines on stderr; -1: any
  std::string out_prefix = "";  // stdout must start with this
  std::string shell_before = "";  // run by the shell just before parsimony
};

void WriteAll(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary) << bytes;
}

std::string Expand(std::string s, const std::string& dir) {
  for (size_t p; (p = s.find("{d}")) != std::string::npos;) s.replace(p, 3, dir);
  return s;
}

std::string Encode(const std::string& ext, const cv::Mat& image) {
  std::vector<uint8_t> bytes;
  cv::imencode(ext, image, bytes);
  return std::string(bytes.begin(), bytes.end());
}

// The corpus every case sees: a small drawing in several formats, damaged
// copies, links, a FIFO, an image header too large for OpenCV.
void WriteCorpus(const std::string& d) {
  testing::DrawingOptions o;
  o.width = 96;
  o.height = 64;
  o.num_curves = 3;
  o.margin = 8;
  o.seed = 5;
  const cv::Mat drawing = testing::GenerateDrawing(o).image;
  const std::string png = Encode(".png", drawing);
  const std::string jpeg = Encode(".jpg", drawing);
  const std::string bmp = Encode(".bmp", drawing);
  WriteAll(d + "/x.png", png);
  WriteAll(d + "/x.jpg", jpeg);
  WriteAll(d + "/t25.jpg", jpeg.substr(0, jpeg.size() / 4));
  WriteAll(d + "/t50.jpg", jpeg.substr(0, jpeg.size() / 2));
  WriteAll(d + "/short2.jpg", jpeg.substr(0, jpeg.size() - 2));
  std::string corrupt = jpeg;
  corrupt[corrupt.size() * 2 / 3] = static_cast<char>(0xFF);
  corrupt[corrupt.size() * 2 / 3 + 1] = static_cast<char>(0xD5);
  WriteAll(d + "/corrupt.jpg", corrupt);
  WriteAll(d + "/t.png", png.substr(0, png.size() / 2));
  WriteAll(d + "/t.bmp", bmp.substr(0, bmp.size() / 2));
  WriteAll(d + "/tiny.png", Encode(".png", cv::Mat(1, 1, CV_8UC1, cv::Scalar(0))));
  cv::Mat scribbles = drawing.clone();
  cv::cvtColor(scribbles, scribbles, cv::COLOR_GRAY2BGR);
  WriteAll(d + "/s.png", Encode(".png", scribbles));
  // IHDR of 40000 x 40000 (1.6 Gpx, above OpenCV's 2^30) and nothing else.
  std::string huge = "\x89PNG\r\n\x1a\n" + std::string("\0\0\0\x0dIHDR", 8) +
                     std::string("\0\0\x9c\x40\0\0\x9c\x40\x08\x00\0\0\0", 13) +
                     std::string(4, '\0');
  WriteAll(d + "/huge.png", huge);
  WriteAll(d + "/old.svg", "old");
  fs::create_symlink(d + "/old.svg", d + "/link.svg");
  fs::create_symlink(d + "/missing/x.svg", d + "/dangling.svg");
  fs::create_symlink(d + "/x.png", d + "/alias.svg");
  ::mkfifo((d + "/fifo").c_str(), 0600);
  fs::create_directories(d + "/in");
  WriteAll(d + "/in/good.png", png);
  WriteAll(d + "/in/bad.jpg", jpeg.substr(0, jpeg.size() / 2));
}

const std::vector<Case>& Cases() {
  const std::string sk = "sketch {d}/x.png --quiet ";
  static const std::vector<Case> cases = {
      // --- Data loss ---------------------------------------------------------
      {"DevNullStaysADevice", sk + "-o /dev/null --report /dev/null", 0, {}, {},
       {{"/dev/null", State::kCharDevice}}, 0},
      {"DevFullFails", sk + "-o /dev/full", 1, {"/dev/full", "No space left on device"}, {},
       {{"/dev/full", State::kCharDevice}}},
      {"FifoWrittenInPlace", sk + "-o {d}/fifo", 0, {}, {},
       {{"{d}/fifo", State::kFifo}, {"{d}/fifo.out", State::kSvg}}, 0, "",
       "(cat {d}/fifo > {d}/fifo.out &);"},
      {"StandardOutput", sk + "-o -", 0, {}, {}, {}, 0, "<?xml"},
      // stdout redirected to a file: appended to, never replaced by rename.
      {"DevStdoutAppendsToTheRedirectedFile", sk + "-o /dev/stdout >> {d}/log.svg", 0, {}, {},
       {{"{d}/log.svg", State::kKeptThenSvg}}, 0, "", "echo kept > {d}/log.svg;"},
      {"TwoOutputsOnStandardOutput", sk + "-o - --report /dev/stdout", 2, {"is also -o"}},
      {"SvgOnStandardOutputGetsNoBriefLine", "dpp decompress {d}/a.dpp -o {d}/a.png --svg - --quiet",
       0, {}, {}, {}, 0, "<?xml", "{b} dpp compress {d}/x.png -o {d}/a.dpp --quiet;"},
      {"SymlinkTargetWritten", sk + "-o {d}/link.svg", 0, {}, {},
       {{"{d}/link.svg", State::kSymlink}, {"{d}/old.svg", State::kSvg}}, 0},
      {"DanglingSymlinkRefused", sk + "-o {d}/dangling.svg", 2,
       {"dangling.svg", "symbolic link to a missing file"}, {},
       {{"{d}/dangling.svg", State::kSymlink}, {"{d}/missing", State::kAbsent}}},
      {"OutputIsInput", "sketch {d}/x.png -o {d}/x.png", 2, {"-o", "x.png", "is the input"}, {},
       {{"{d}/x.png", State::kUnchanged}}},
      {"OutputIsInputThroughALink", sk + "-o {d}/alias.svg", 2, {"alias.svg", "is the input"},
       {}, {{"{d}/x.png", State::kUnchanged}}},
      {"ReportIsInput", sk + "-o {d}/a.svg --report {d}/x.png", 2, {"--report", "is the input"},
       {}, {{"{d}/x.png", State::kUnchanged}, {"{d}/a.svg", State::kAbsent}}},
      {"OutputIsReport", sk + "-o {d}/a.svg --report {d}/a.svg", 2,
       {"--report", "is also -o"}, {}, {{"{d}/a.svg", State::kAbsent}}},
      {"DumpIsOutput", sk + "-o {d}/a.svg --dump-initial {d}/a.svg", 2,
       {"--dump-initial", "is also -o"}, {}, {{"{d}/a.svg", State::kAbsent}}},
      {"ScribblesAreOutput", "dpp contour {d}/x.png --scribbles {d}/s.png -o {d}/s.png", 2,
       {"is the --scribbles input"}, {}, {{"{d}/s.png", State::kUnchanged}}},
      {"DecodedSvgIsInput", "dpp decompress {d}/x.png --svg {d}/x.png", 2, {"is the input"}, {},
       {{"{d}/x.png", State::kUnchanged}}},
      // --- Paths checked before any work --------------------------------------
      // An hour of annealing: a check made after the work would time out.
      {"MissingOutputDirectoryBeforeWork",
       sk + "--max-seconds 3600 -o {d}/no/a.svg", 2, {"no/a.svg", "does not exist"}},
      {"BadReportBeforeOutput", sk + "--max-seconds 3600 -o {d}/a.svg --report {d}/no/r.json", 2,
       {"--report", "no/r.json", "does not exist"}, {}, {{"{d}/a.svg", State::kAbsent}}},
      {"OutputErrorShownFirst", sk + "-o {d}/no1/a.svg --report {d}/no2/r.json", 2, {"no1"},
       {"no2"}},
      {"OutputIsADirectory", sk + "-o {d}/in", 2, {"is a directory"}},
      {"EmptyOutput", sk + "-o ''", 2, {"--output ''"}},
      {"EmptyReport", sk + "-o {d}/a.svg --report ''", 2, {"--report ''"}, {},
       {{"{d}/a.svg", State::kAbsent}}},
      {"WrongExtension", sk + "-o {d}/out.png", 2, {"writes SVG", "out.svg"}, {},
       {{"{d}/out.png", State::kAbsent}}},
      {"WrongReportExtension", sk + "-o {d}/a.svg --report {d}/r.txt", 2, {"JSON", "r.json"}},
      // --- Broken inputs called good ----------------------------------------
      {"TruncatedJpegQuarter", "check {d}/t25.jpg", 1, {"t25.jpg", "damaged", "--accept-damaged"}},
      {"TruncatedJpegHalf", "check {d}/t50.jpg", 1, {"t50.jpg", "damaged"}},
      {"TruncatedJpegEndMarker", "check {d}/short2.jpg", 1, {"short2.jpg", "damaged"}},
      {"CorruptJpegScan", "check {d}/corrupt.jpg", 1, {"corrupt.jpg", "damaged"}},
      {"DamagedJpegAccepted", "sketch {d}/t50.jpg --quiet --accept-damaged -o {d}/a.svg", 0,
       {"warning", "t50.jpg", "damaged"}, {"error"}, {{"{d}/a.svg", State::kSvg}}},
      // One line for the image, one for the batch's summary.
      {"DamagedJpegInABatch", "batch sketch {d}/in -o {d}/out --quiet", 1,
       {"bad.jpg", "damaged", "1 of 2 input(s) failed"},
       {}, {{"{d}/out/good.svg", State::kSvg}, {"{d}/out/bad.svg", State::kAbsent}}, 2},
      // --- One line, no library noise -----------------------------------------
      {"TruncatedPng", "check {d}/t.png", 1, {"t.png", "truncated"}, {"libpng error"}},
      {"TruncatedBmp", "check {d}/t.bmp", 1, {"t.bmp", "corrupt or truncated"}, {"imdecode_"}},
      // --- Flags in the user's words ------------------------------------------
      {"LambdaOutOfRange", sk + "--lambda 1.5", 2, {"--lambda 1.5: must be in [0, 1]"}},
      {"HexRefused", sk + "--lambda 0x10", 2, {"--lambda 0x10: not a decimal number"}},
      {"NanRefused", sk + "--mu nan", 2, {"--mu nan: not a decimal number"}},
      {"AbsurdSecondsRefused", sk + "--max-seconds 99999999999999999999", 2,
       {"--max-seconds 99999999999999999999: must be in (0, 604800], or -1"}},
      {"NegativeMu", sk + "--mu -1", 2, {"--mu -1: must be in [0, 1000]"}},
      {"FewProposals", "dpp lines {d}/x.png --proposals 10", 2,
       {"--proposals 10: must be in [1000, "}},
      {"ZeroChains", "dpp compress {d}/x.png --chains 0", 2, {"--chains 0: must be in [1, 256]"}},
      {"ZeroPoisson", "dpp compress {d}/x.png --poisson 0", 2, {"--poisson 0: must be in (0, "}},
      {"ZeroThreads", sk + "--threads 0", 2, {"--threads 0: must be in [1, 1024], or -1 (all"}},
      {"StrokeWidthZero", sk + "--stroke-width 0", 2,
       {"--stroke-width 0: must be in (0, 1000], or -1"}},
      {"BlankInteger", sk + "--seed ' 5'", 2, {"--seed  5: not a decimal integer"}},
      {"MaxPixelsZero", sk + "--max-pixels 0", 2, {"--max-pixels 0: must be in [1, 1073741824]"}},
      {"MaxPixelsExceeded", "check {d}/x.png --max-pixels 100", 1,
       {"x.png", "more than --max-pixels (100)", "raise --max-pixels"}},
      {"HeaderAboveOpenCvLimit", "check {d}/huge.png --max-pixels 1073741824", 1,
       {"huge.png", "1600000000 pixels", "2^30"}, {"corrupt"}},
      {"ScaleRange", "dpp decompress {d}/x.png --scale 20", 2, {"--scale 20: must be in (0, 16]"}},
      {"BytesMalformed", "dpp compress {d}/x.png --bytes 4Q", 2, {"--bytes 4Q: expects a size"}},
      {"BytesWithPoints", "dpp compress {d}/x.png --bytes 4K --points 9", 2,
       {"--bytes and --points"}},
      {"BytesBelowTheHeader", "dpp compress {d}/x.png -o {d}/a.dpp --bytes 10", 1,
       {"--bytes 10: a .dpp file of this image takes at least"}, {},
       {{"{d}/a.dpp", State::kAbsent}}},
      // --- Stale words -------------------------------------------------------
      {"DppSketchNamesItself", "dpp sketch {d}/tiny.png --quiet", 1, {"dpp sketch needs"},
       {"dpp lines"}},
      {"DppListsEverySubcommand", "dpp", 2, {"compress", "decompress", "lines", "contour",
       "sketch"}},
      {"PathsAsTyped", sk + "--constraints '{d}/my c.json'", 1, {"'{d}/my c.json'"}, {"\"{d}"}},
  };
  return cases;
}

void PrintTo(const Case& c, std::ostream* os) { *os << c.name << ": parsimony " << c.args; }

class SafetyTest : public ::testing::TestWithParam<Case> {};

// "0.000000"-style numbers and struct field names are not the user's words;
// the others are what libraries print on their own.
const std::vector<std::string> kNeverOnStderr = {
    ".000000", "Options.", "libpng error", "libpng warning", "imdecode_", "\nCorrupt JPEG", "Premature end of JPEG file\n",
    "OpenCV(", "[ERROR", "[ WARN"};

TEST_P(SafetyTest, Run) {
  const Case& c = GetParam();
  const std::string d =
      (fs::temp_directory_path() / ("parsimony_safety_" + std::to_string(::getpid()) + "_" + c.name))
          .string();
  fs::remove_all(d);
  fs::create_directories(d);
  WriteCorpus(d);
  std::vector<std::pair<std::string, std::string>> before;
  for (const FileCheck& f : c.files) {
    const std::string path = Expand(f.path, d);
    if (f.state == State::kUnchanged) before.emplace_back(path, ReadAll(path));
  }

  std::string before_cmd = Expand(c.shell_before, d);
  for (size_t p; (p = before_cmd.find("{b}")) != std::string::npos;) {
    before_cmd.replace(p, 3, PARSIMONY_BINARY_DIR "/scheduler/parsimony");
  }
  const Outcome o = RunParsimony(Expand(c.args, d), before_cmd);
  EXPECT_EQ(o.code, c.code) << o.err;
  if (c.err_lines >= 0) {
    EXPECT_EQ(Lines(o.err), c.err_lines) << o.err;
  }
  for (const std::string& w : c.err_has) {
    EXPECT_NE(o.err.find(Expand(w, d)), std::string::npos) << "wanted '" << w << "' in\n" << o.err;
  }
  for (const std::string& w : c.err_lacks) {
    EXPECT_EQ(o.err.find(Expand(w, d)), std::string::npos) << "'" << w << "' in\n" << o.err;
  }
  for (const std::string& w : kNeverOnStderr) {
    EXPECT_EQ(o.err.find(w), std::string::npos) << "'" << w << "' in\n" << o.err;
  }
  if (!c.out_prefix.empty()) {
    EXPECT_EQ(o.out.rfind(c.out_prefix, 0), 0u) << o.out.substr(0, 200);
    // Nothing after the document: no result line on a stdout that carries it.
    if (c.out_prefix == "<?xml") {
      EXPECT_EQ(o.out.substr(o.out.size() - std::min<size_t>(o.out.size(), 7)), "</svg>\n");
    }
  }

  for (const FileCheck& f : c.files) {
    const std::string path = Expand(f.path, d);
    struct stat st, lst;
    const bool exists = ::stat(path.c_str(), &st) == 0;
    const bool lexists = ::lstat(path.c_str(), &lst) == 0;
    switch (f.state) {
      case State::kUnchanged:
        for (const auto& [p, bytes] : before) {
          if (p == path) {
            EXPECT_TRUE(ReadAll(path) == bytes) << path << " changed";
          }
        }
        break;
      case State::kAbsent:
        EXPECT_FALSE(lexists) << path;
        break;
      case State::kSvg: {
        // A FIFO's reader may still be writing its copy.
        std::string text;
        for (int i = 0; i < 50; ++i) {
          text = ReadAll(path);
          if (text.find("</svg>") != std::string::npos) break;
          std::this_thread::sleep_for(std::chrono::milliseconds(100));
        }
        EXPECT_EQ(text.rfind("<?xml", 0), 0u) << path;
        EXPECT_NE(text.find("</svg>"), std::string::npos) << path;
        break;
      }
      case State::kKeptThenSvg: {
        const std::string text = ReadAll(path);
        EXPECT_EQ(text.rfind("kept\n<?xml", 0), 0u) << text.substr(0, 40);
        EXPECT_NE(text.find("</svg>"), std::string::npos) << path;
        break;
      }
      case State::kCharDevice:
        EXPECT_TRUE(exists && S_ISCHR(st.st_mode)) << path;
        break;
      case State::kFifo:
        EXPECT_TRUE(lexists && S_ISFIFO(lst.st_mode)) << path;
        break;
      case State::kSymlink:
        EXPECT_TRUE(lexists && S_ISLNK(lst.st_mode)) << path;
        break;
    }
  }
  // No temporary left behind, whatever happened.
  for (const auto& entry : fs::recursive_directory_iterator(d)) {
    EXPECT_EQ(entry.path().filename().string().find(".tmp."), std::string::npos)
        << entry.path();
  }
  std::error_code ignored;
  fs::remove_all(d, ignored);
}

INSTANTIATE_TEST_SUITE_P(Cases, SafetyTest, ::testing::ValuesIn(Cases()),
                         [](const ::testing::TestParamInfo<Case>& info) {
                           return info.param.name;
                         });

}  // namespace
}  // namespace parsimony::scheduler
