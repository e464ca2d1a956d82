#include "data/model_files.h"
