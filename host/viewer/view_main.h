// host/viewer — `clpt view`: the interactive preview (GLFW + OpenGL 3.3), a client of the C API.
#pragma once

// Runs `clpt view` with the arguments after "view". Returns the process exit code: 0 on a normal
// close, 1 on an error (bad option, scene or device), 2 when no window can be opened (no display,
// or no OpenGL 3.3 core context), 130 when closed by SIGINT/SIGTERM.
int clpt_view_main(int argc, char** argv);
