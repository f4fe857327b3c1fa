/* Internal: rendering a gnuplot script written by another module (the heap side view). */
#ifndef AD_PLOT_INTERNAL_H
#define AD_PLOT_INTERNAL_H

/* Runs gnuplot (if on PATH) on script, which must write png_path; *rendered (may be NULL)
 * is 1 if a non-empty PNG was made. A stale PNG is removed first; a failed run leaves none.
 * The script should set its terminal as ad_plot_csv's scripts do (pngcairo, else png). */
void ad_plot_render(const char *script, const char *png_path, int *rendered);

#endif
