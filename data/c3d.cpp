// Implemented by its own change; see the header.
#include "data/c3d.h"
