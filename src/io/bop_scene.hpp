#pragma once
// One recording (a simulated run or a real camera) on disk as one BOP scene folder, so that both
// are read by the same code, and real BOP scenes (bop_toolkit's "BOP-scenewise" layout) can be
// read as well: the format and its records (bop_format.hpp), BopSceneWriter
// (bop_scene_writer.hpp) and BopScene, the reader (bop_scene_reader.hpp).
#include "io/bop_format.hpp"
#include "io/bop_scene_reader.hpp"
#include "io/bop_scene_writer.hpp"
