// The embedded tables are generated (cmake/embed_files.cmake); this file only anchors the module.
#include "core/embedded.h"
