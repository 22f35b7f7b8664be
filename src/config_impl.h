/* SPDX-License-Identifier: MIT */
/*
 * config_impl.h - what the configuration's modules share, private to
 * them: config.c (the key table, its checks and config_parse()) calls
 * config_inputs.c (the [inputs] keys together, and their signals
 * resolved against the DBC), which calls nothing of config.c.
 */
#ifndef BUCKETD_CONFIG_IMPL_H
#define BUCKETD_CONFIG_IMPL_H

#include <stddef.h>

#include "bucketd/config.h"

/* The keys of [inputs] together: the cylinders and the file are needed,
 * an input's other keys need the input, a status list its status signal,
 * and the tilt needs pitch, roll and the swing of the 3-D tip
 * (config_inputs.c). */
int config_check_inputs_keys(const struct bkd_inputs *in, char *err, size_t errlen);

#endif
