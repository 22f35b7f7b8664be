/* SPDX-License-Identifier: MIT */
/* tipsigma.c - the tooth tip's Jacobian in its output angles (tipsigma.h). */
#include <math.h>

#include "bucketd/tipsigma.h"

void tipsigma_jacobian(const double len[3], const double q[3], double jq[2][3])
{
	for (int i = 0; i < 3; i++) {
		jq[0][i] = -len[i] * sin(q[i]);
		jq[1][i] = len[i] * cos(q[i]);
	}
}
