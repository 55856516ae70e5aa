// Umbrella header: the whole public icomp API.
#pragma once

#include "icomp/core/error.hpp"
#include "icomp/core/mesh.hpp"
#include "icomp/core/progress.hpp"
#include "icomp/core/topology.hpp"
