// Implemented by its own change; see the header.
#include "data/camera_files.h"
