/* libanchordem — output: VTK XML particle snapshots with a ParaView .pvd series, CSV time
 * series with a `# key: value` metadata header, and gnuplot PNG plots.
 *
 * Writers refuse non-finite data (AD_ERR_DIVERGED) rather than write it out; files are
 * written to a temporary name and renamed into place, so a failed write never leaves a
 * truncated file under the final name.
 *
 * Copyright (C) 2026 the libanchordem authors. GPL-3.0-or-later. */
#ifndef ANCHORDEM_RECORD_H
#define ANCHORDEM_RECORD_H

#include "base.h"
#include "types.h"

#ifdef __cplusplus
extern "C" {
#endif

/* ---- VTK series (.vtu per snapshot + one .pvd) ---- */
typedef struct ad_vtk_series ad_vtk_series;
/* Snapshots go to "<dir>/<basename>_<k>.vtu" and the index to "<dir>/<basename>.pvd".
 * dir must exist. */
ad_status ad_vtk_series_create(const char *dir, const char *basename, ad_vtk_series **out);
/* Writes one snapshot of the view (points; point data: radius, velocity, angular_velocity,
 * force, zone, material, id) at the view's time, and rewrites the .pvd index so that it is
 * complete after every call. */
ad_status ad_vtk_series_write(ad_vtk_series *s, const ad_particle_view *view);
/* Extra per-particle scalar fields for the next write (e.g. the bond "stressed" flag):
 * name and n values; the pointer must stay valid until that write. Up to 8 per write. */
ad_status ad_vtk_series_add_scalar(ad_vtk_series *s, const char *name, const double *values,
                                   size_t n);
size_t ad_vtk_series_count(const ad_vtk_series *s);
void ad_vtk_series_destroy(ad_vtk_series *s);
/* One-off snapshot to a .vtu path. */
ad_status ad_vtk_write_particles(const char *path, const ad_particle_view *view);

/* ---- CSV time series ---- */
typedef struct ad_csv ad_csv;
/* Opens path for writing (temporary name until ad_csv_close). columns: n_columns names
 * with their unit in the name ("time_s", "kinetic_energy_J"). */
ad_status ad_csv_create(const char *path, const char *const *columns, int n_columns,
                        ad_csv **out);
/* Adds a "# key: value" metadata line; only before the first row. */
ad_status ad_csv_meta(ad_csv *c, const char *key, const char *value);
/* Appends one row of n_columns values (printed with 17 significant digits, so that a
 * reader gets the same doubles back). AD_ERR_DIVERGED for non-finite values: that row is
 * not written, the file stays open, and ad_csv_close still keeps the rows before it (a run
 * that diverged keeps its history up to the failure). */
ad_status ad_csv_row(ad_csv *c, const double *values);
/* Flushes, closes and renames into place. AD_ERR_IO if any write failed. Accepts NULL. */
ad_status ad_csv_close(ad_csv *c);

/* ---- plots ---- */
/* Writes "<png_path>.gp" (a gnuplot script plotting the columns y_columns against column
 * x_column of a closed CSV file written by ad_csv; columns count from 0) and, if gnuplot is
 * on PATH, renders it to png_path. *rendered (may be NULL) is 1 if the PNG was made.
 * AD_ERR_IO if the CSV cannot be read or the script cannot be written; AD_ERR_INVALID for
 * a column beyond the file's. A missing or failing gnuplot is not an error (rendered = 0). */
ad_status ad_plot_csv(const char *csv_path, const char *png_path, const char *title,
                      int x_column, const int *y_columns, int n_y, int *rendered);
/* Runs gnuplot on a script file the caller wrote (for plots ad_plot_csv cannot express).
 * *rendered (may be NULL) is 1 if gnuplot ran and exited with 0, 0 if gnuplot is missing
 * or failed; the script stays either way. */
ad_status ad_plot_script(const char *script_path, int *rendered);

#ifdef __cplusplus
}
#endif
#endif
