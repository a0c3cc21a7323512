// host/viewer — OpenGL 3.3 core entry points and GLFW, included in one place.
// The viewer calls GL 3.3 core functions directly: <GL/glcorearb.h> with GL_GLEXT_PROTOTYPES
// declares them, and libGL (Mesa, NVIDIA, GLVND) exports every core entry point up to 4.x, so no
// loader is needed. (Dear ImGui's OpenGL3 backend loads its own functions.)
#pragma once
#define GL_GLEXT_PROTOTYPES 1
#include <GL/glcorearb.h>
#define GLFW_INCLUDE_NONE
#include <GLFW/glfw3.h>
