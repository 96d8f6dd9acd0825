// Interference, second half (§5.1.5), end to end in the simulator: a document slid under a
// projected photo is noticed through the IR image (ProjectabilityCache) and the layout moves the
// photo off it; while nothing changes, nothing moves. The experiment is bench/layout/slide.cpp
// (the same code as layout_bench's `slide` section), checked here against the simulator's ground
// truth of the document's ink.
#include <gtest/gtest.h>

#include "slide.hpp"

using namespace flowput;

TEST(Slide, DocumentSlidUnderAProjectedPhotoIsLeftWithinFiveFrames) {
  bench::SlideConfig cfg;
  cfg.frames = 100;  // the document stops at frame ≈ 87 (0.5 s + 24 cm at 10 cm/s)
  cfg.pictures = false;
  const bench::SlideResult r = bench::run_slide(cfg);
  // First half: with the photo projected on the unchanged white table the layout does not move
  // anything (exactly: the cache keeps the clean colour, so the map does not change at all).
  EXPECT_GE(r.frames_before, 30);
  EXPECT_EQ(r.still_path_mm, 0.0);
  EXPECT_EQ(r.label_path_mm, 0.0);  // the label, far from the document, never moves
  // The cached P under the photo is the bare white table's (≈ 14), not its own projection's.
  EXPECT_LT(r.p_under_before, 30);
  // Second half: the ink does get under the photo (the test would be empty otherwise) ...
  ASSERT_GE(r.first_under, 0);
  // ... the map turns bad there through the IR stand-in ...
  EXPECT_GT(r.p_doc_when_under, 50);
  // ... and the photo leaves within 5 frames at 30 Hz each time the sliding document reaches it
  // (N = 3 measured; 5 is the target), and sits on no ink at the end.
  EXPECT_LE(r.longest_under, 5);
  EXPECT_GE(r.moves, 1);
  EXPECT_EQ(r.final_overlap_cm2, 0.0);
}
