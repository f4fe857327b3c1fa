/* libanchordem — the one include a user needs.
 * A C library simulating how an asteroid probe anchors in regolith with the discrete
 * element method. See README.md and docs/.
 * Copyright (C) 2026 the libanchordem authors. GPL-3.0-or-later. */
#ifndef ANCHORDEM_H
#define ANCHORDEM_H
#include "base.h"
#include "types.h"
#include "bed.h"
#include "bond.h"
#include "probe.h"
#include "scenario.h"
#include "study.h"
#include "record.h"
#include "recording.h"
#include "materials.h"
#include "calib.h"
#include "validate.h"
#include "checkpoint.h"
#endif
