/* SPDX-License-Identifier: MIT */
/* tipsigma.c - the tooth tip's Jacobian in its output angles, and the
 * geometry's share of its covariance (tipsigma.h). */
#include <math.h>

#include "bucketd/tipsigma.h"

void tipsigma_jacobian(const double len[3], const double q[3], double jq[2][3])
{
	for (int i = 0; i < 3; i++) {
		jq[0][i] = -len[i] * sin(q[i]);
		jq[1][i] = len[i] * cos(q[i]);
	}
}

void tipsigma_geometry(const double len[3], const double q[3], const double cov[BKD_GEOM_NCOV],
		       double c2[3])
{
	double m[2][BKD_GEOM_N], s[BKD_GEOM_N][BKD_GEOM_N], ms[2][BKD_GEOM_N];

	for (int i = 0; i < 3; i++) {
		double sn = sin(q[i]), cs = cos(q[i]);

		m[0][i] = -len[i] * sn;
		m[1][i] = len[i] * cs;
		m[0][3 + i] = cs;
		m[1][3 + i] = sn;
	}
	for (int i = 0, n = 0; i < BKD_GEOM_N; i++)
		for (int j = i; j < BKD_GEOM_N; j++, n++)
			s[i][j] = s[j][i] = cov[n];
	for (int r = 0; r < 2; r++)
		for (int j = 0; j < BKD_GEOM_N; j++) {
			ms[r][j] = 0.0;
			for (int i = 0; i < BKD_GEOM_N; i++)
				ms[r][j] += m[r][i] * s[i][j];
		}
	c2[0] = c2[1] = c2[2] = 0.0;
	for (int j = 0; j < BKD_GEOM_N; j++) {
		c2[0] += ms[0][j] * m[0][j];
		c2[1] += ms[0][j] * m[1][j];
		c2[2] += ms[1][j] * m[1][j];
	}
}
