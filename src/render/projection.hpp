#pragma once
// The projector model in OpenGL terms: pure math, no GL calls, so it is tested without a context.
//
// The projector is an OpenCV camera (core/camera_model.hpp: x right, y down, z forward, pixel
// centres at integers). A point lights projector pixel project(T_projector_table * p), so drawing
// the scene as that camera sees it gives the image to project. GL's clip space has y up and looks
// down -z; gl_projection() maps the OpenCV frame straight to clip space (no flip), so that GL's
// framebuffer row r *is* image row r: glReadPixels returns the image top row first, and a window
// shows it with a flipped blit.
//
// Lens distortion cannot be done by a projection matrix. The scene is drawn through a pinhole
// (`undistorted_view`: the same focal length, enlarged so that every ray of the real projector is
// inside it), then a remap pass looks up, for each projector pixel, where its ray fell in the
// pinhole image (`distortion_map`).
#include <Eigen/Core>
#include <vector>

#include "core/camera_model.hpp"

namespace flowput::render {

// Clip-space projection of the pinhole part of `cam` (fx fy cx cy, size) for depths in
// [near_m, far_m]: NDC x = 2 (u + 0.5) / W − 1, NDC y = 2 (v + 0.5) / H − 1 with (u, v) the
// OpenCV pixel; NDC z from −1 at near_m to 1 at far_m.
Eigen::Matrix4f gl_projection(const CameraModel& cam, float near_m, float far_m);

// A pinhole camera (no distortion) with `cam`'s focal length times `supersample`, whose image
// contains the undistorted rays of all of `cam`'s pixels with `margin_px` to spare.
// With zero distortion and supersample 1 it is `cam` itself.
CameraModel undistorted_view(const CameraModel& cam, float supersample = 1.0f, int margin_px = 2);

// For every pixel (u, v) of `cam`, row-major, the pixel (x, y) of `pinhole` that sees the same ray:
// 2 floats a pixel.
std::vector<float> distortion_map(const CameraModel& cam, const CameraModel& pinhole);

}  // namespace flowput::render
