/// @brief The OpenGL 4.5 core API as linked from libglvnd's libOpenGL (no loader needed).
#pragma once

// libOpenGL exports every core entry point and dispatches to the vendor library that owns the
// current EGL context, so prototypes can be called directly instead of loaded by hand.
#ifndef GL_GLEXT_PROTOTYPES
#define GL_GLEXT_PROTOTYPES 1
#endif
#include <GL/glcorearb.h>
