// Implemented by its own change; see the header.
#include "data/bvh.h"
