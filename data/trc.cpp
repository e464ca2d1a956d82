// Implemented by its own change; see the header.
#include "data/trc.h"
