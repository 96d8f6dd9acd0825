// docs/EXTENDING.md quotes its examples verbatim: each fenced block after a line
// "<!-- verbatim: docs/examples/extending/FILE -->" is that file, byte for byte, and every file of
// docs/examples/extending/ is quoted, so the document cannot drift from the code the tests build
// and run (tests/sensor/extending_source_test.cpp, tests/apps/extending_app_test.cpp and .py).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

namespace {
namespace fs = std::filesystem;

std::string read(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  EXPECT_TRUE(in) << "cannot read " << p;
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(ExtendingDoc, CodeBlocksAreTheExampleFilesVerbatim) {
  const fs::path root = FLOWPUT_SOURCE_DIR;
  const std::string doc = read(root / "docs" / "EXTENDING.md");
  const std::string marker = "<!-- verbatim: ";
  std::set<std::string> quoted;
  for (size_t at = doc.find(marker); at != std::string::npos; at = doc.find(marker, at + 1)) {
    const size_t name_end = doc.find(" -->\n", at);
    ASSERT_NE(name_end, std::string::npos) << "unterminated marker at offset " << at;
    const std::string file = doc.substr(at + marker.size(), name_end - at - marker.size());
    // The fence opens on the next line ("```cpp" / "```python") and closes with "```" alone.
    const size_t open = name_end + 5;
    ASSERT_EQ(doc.compare(open, 3, "```"), 0) << file << ": no code block right after its marker";
    const size_t body = doc.find('\n', open) + 1;
    const size_t close = doc.find("\n```\n", body - 1);
    ASSERT_NE(close, std::string::npos) << file << ": the code block does not close";
    EXPECT_EQ(doc.substr(body, close + 1 - body), read(root / file)) << file << " differs from its quote in docs/EXTENDING.md";
    quoted.insert(file);
  }
  int files = 0;
  for (const auto& e : fs::directory_iterator(root / "docs" / "examples" / "extending")) {
    ++files;
    const std::string rel = "docs/examples/extending/" + e.path().filename().string();
    EXPECT_TRUE(quoted.count(rel)) << rel << " is not quoted in docs/EXTENDING.md";
  }
  EXPECT_EQ(files, 4) << "the frame source, the model reader, the C++ app and the Python app";
  EXPECT_EQ(quoted.size(), 4u);
}

}  // namespace
