// Kept while the floors move to the base module's headers; new code includes those directly.
#pragma once

#include "kestrel/base/format.hpp"
#include "kestrel/base/invalid_input.hpp"
#include "kestrel/base/types.hpp"
