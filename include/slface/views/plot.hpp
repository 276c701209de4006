// Figures as PNG files, drawn with OpenCV: the timeline of facial states (the paper's Figure
// 5) and the box-and-whisker plot of MCCs (its Figure 4). Plain inputs (names, per-frame state
// indices, values), no classifier types, so any source (an estimate, an .eaf's tiers) can be
// drawn. Files are written atomically (a temporary file in the same folder, then a rename).
// The functions are reentrant; nothing is shared between calls.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "slface/pipeline/segments.hpp"
#include "slface/core/types.hpp"

namespace slface {
inline namespace v1 {

// Rgb (an 8-bit colour) is in slface/types.hpp, shared with the ELAN time series.

/// A pixel rectangle of a figure, x right, y down.
struct PixelRect {
    int x = 0, y = 0, width = 0, height = 0;
};

// ------------------------------------------------------------------ timeline (Figure 5)

/// One facial element over time: `states[i]` is frame i's state, an index into `state_names`
/// (any negative value = unknown, drawn grey and hatched).
struct TimelineRow {
    std::string name;                      ///< e.g. "Eyebrow", "Eye", "V mouth", "H mouth"
    std::vector<int> states;               ///< one per frame of TimelinePlot::times_ms
    std::vector<std::string> state_names;  ///< e.g. {"lowered", "neutral", "raised"}
    /// One per state; empty = table7_colours(name, state_names).
    std::vector<Rgb> colours;
};

/// Labelled time spans drawn as a row (head movements, blinks); nothing is drawn between them.
struct TimelineSegmentRow {
    std::string name;  ///< e.g. "Head"
    std::vector<Segment> segments;
    /// Colours by value; a value not listed gets event_colour(value).
    std::vector<std::pair<std::string, Rgb>> colours;
};

struct TimelinePlot {
    std::vector<double> times_ms;  ///< the frames' times, ascending; a frame covers [t_i, t_i+1)
    double frame_ms = 0.0;         ///< the last frame's length; <= 0: the median spacing
    std::string title;             ///< drawn at the top when not empty
    std::string rows_label;        ///< drawn above `rows` when not empty (e.g. "estimated")
    std::vector<TimelineRow> rows;
    /// A second block below `rows` (e.g. the ground truth from an .eaf), same frame times.
    std::string reference_label = "ground truth";
    std::vector<TimelineRow> reference_rows;
    /// Rows of segments below both blocks (e.g. the head movement events).
    std::vector<TimelineSegmentRow> segment_rows;
};

struct TimelineOptions {
    int max_width = 2000;        ///< the figure is never wider than this
    int pixels_per_frame = 4;    ///< when the frames fit in max_width
    int label_width = 120;       ///< the column of row names on the left
    int row_height = 24;
    int row_gap = 4;
    int margin = 12;             ///< around the figure
};

/// Where things are in a timeline figure (for tests and for drawing over it).
struct SLFACE_API TimelineLayout {
    int width = 0, height = 0;   ///< the figure's size
    PixelRect data;              ///< the area of the bars (all rows share its x range)
    std::vector<PixelRect> rows;            ///< the bar of each of TimelinePlot::rows
    std::vector<PixelRect> reference_rows;  ///< ... of reference_rows
    std::vector<PixelRect> segment_rows;    ///< ... of segment_rows
    double start_ms = 0.0, end_ms = 0.0;    ///< the time span of data.x .. data.x + data.width
    /// The figure's column that shows `time_ms` (clamped to the data area).
    int column_of(double time_ms) const;
};

/// The Table 7 colours of an element's states, by the row's name (case-insensitive: "brow"
/// = eyebrow; "v mouth", "mouth_v", "vertical" = vertical mouth; "h mouth", "mouth_h",
/// "horizontal" = horizontal mouth; otherwise "eye" = eye) and each state's name:
///   eyebrow: lowered red, neutral white, raised green;
///   eye: closed red, squint yellow, open white, wide green;
///   V mouth: closed white, open green, wide yellow;
///   H mouth: relaxed white, narrow yellow, wide green.
/// A state the table does not name (or any state of an unknown element) gets a distinct
/// colour from a fixed palette of blue, orange, purple, cyan, ... Always one colour per state.
SLFACE_API std::vector<Rgb> table7_colours(const std::string& element,
                                           const std::vector<std::string>& state_names);

/// The colour of a head movement or eye event value: nod blue, shake orange, tilt purple,
/// turn cyan, blink yellow, closed red (by the first word, case-insensitive); any other value a
/// fixed colour derived from its text.
SLFACE_API Rgb event_colour(const std::string& value);

/// The colour of unknown frames (a grey; the hatch lines are a darker grey) and of the
/// figure's background (dark, so that white bars stand out).
SLFACE_API Rgb timeline_unknown_colour();
SLFACE_API Rgb timeline_background_colour();

/// The layout render_timeline uses.
/// The time span is [times_ms.front(), times_ms.back() + frame length], widened to cover the
/// segment rows' segments (or only theirs when there are no frames). Width: the data area is
/// pixels_per_frame per frame when label_width + frames * pixels_per_frame + 2 * margin <=
/// max_width, else what is left of max_width; the figure is label_width + data width + 2 *
/// margin wide. Height: margin, the title (28 px) when set, each block's label (20 px) when
/// set, row_height + row_gap per row, a block gap (12 px) between blocks, the time axis (36
/// px), the legend (22 px per line) and margin.
/// Requires: at least one row, reference row or segment row; every row's states as many as
/// times_ms; times_ms finite and ascending; a time span > 0; max_width large enough for the
/// labels and 16 data columns; pixels_per_frame, row_height >= 1 (otherwise
/// Error(invalid_argument)).
SLFACE_API TimelineLayout timeline_layout(const TimelinePlot& plot, const TimelineOptions& options = {});

/// The timeline figure as an 8-bit BGR image of timeline_layout's size. Each data column shows
/// the state that covers most of the column's time span (ties: a known state over unknown,
/// then the lower index), so long videos are aggregated by majority. Unknown is grey with
/// darker diagonal hatching; a state index >= state_names.size() counts as unknown. Below the
/// rows, a time axis in seconds (ticks at 1, 2 or 5 x 10^k s, about every 100 px); then a
/// legend: one line per distinct (states, colours) of the rows, and one for the segment rows'
/// values.
/// Requires / throws: as timeline_layout.
SLFACE_API cv::Mat render_timeline(const TimelinePlot& plot, const TimelineOptions& options = {});

/// render_timeline written to `png_path` as PNG (whatever the extension).
/// Throws: as timeline_layout; Error(exists) when the file exists and !overwrite; Error(io)
/// when it cannot be written (e.g. its folder is missing).
SLFACE_API void write_timeline_png(const TimelinePlot& plot, const std::string& png_path,
                                   const TimelineOptions& options = {}, bool overwrite = false);

// ------------------------------------------------------------------ box plot (Figure 4)

/// One box: a label (e.g. "eyebrow NB LEM") and its values (e.g. one MCC per test video).
struct BoxGroup {
    std::string label;
    std::vector<double> values;
};

/// The numbers a box shows.
struct BoxStats {
    std::size_t count = 0;  ///< finite values used
    double median = 0.0;
    double q1 = 0.0, q3 = 0.0;  ///< 25th and 75th percentiles (linear interpolation between
                                ///< order statistics, as numpy's default)
    /// The most extreme values within [q1 - 1.5 IQR, q3 + 1.5 IQR] (IQR = q3 - q1): for normal
    /// data about 99.3% coverage, the paper's boundaries (and matplotlib's default).
    double whisker_low = 0.0, whisker_high = 0.0;
    std::vector<double> outliers;  ///< the values beyond the whiskers, ascending
};

/// The statistics of the finite values of `values`; std::nullopt when there are none.
SLFACE_API std::optional<BoxStats> box_stats(const std::vector<double>& values);

struct BoxPlotOptions {
    std::string title;
    std::string y_label = "MCC";
    double y_min = -1.0, y_max = 1.0;  ///< the y axis; values outside are drawn at the edge
    double y_tick = 0.25;              ///< grid lines and tick labels every y_tick
    int group_width = 90;              ///< px per group
    int plot_height = 400;             ///< px of the value axis
    bool draw_points = true;           ///< every value as a small dot beside its box
};

/// Where things are in a box plot.
struct SLFACE_API BoxPlotLayout {
    int width = 0, height = 0;
    PixelRect plot;  ///< the axes' area: y_max at plot.y, y_min at plot.y + plot.height - 1
    double y_min = -1.0, y_max = 1.0;
    std::vector<int> group_centres;  ///< the x of each group's box centre
    /// The figure's row of value `v` (clamped to the axis).
    int row_of(double v) const;
};

/// The layout render_boxplot uses. Width: 70 px (axis labels) + groups * group_width + 20 px;
/// height: 16 px + the title (28 px) when set + plot_height + 8 px + the group labels (16 px a
/// line; labels wrap at spaces to group_width, 1 to 3 lines, the most any group needs) + 12 px.
/// Requires: at least one group; y_min < y_max, both finite; y_tick > 0; group_width >= 20;
/// plot_height >= 50 (otherwise Error(invalid_argument)).
SLFACE_API BoxPlotLayout boxplot_layout(const std::vector<BoxGroup>& groups, const BoxPlotOptions& options = {});

/// The box plot as an 8-bit BGR image (white background): per group, the box from q1 to q3
/// with a line at the median, whiskers, outliers as open circles and, with draw_points, every
/// value as a dot; a group with one or two values shows its points and the median line (the
/// box collapses); a group without finite values only its label. Grid lines and tick labels on
/// the y axis, the y label, the title.
/// Requires / throws: as boxplot_layout.
SLFACE_API cv::Mat render_boxplot(const std::vector<BoxGroup>& groups, const BoxPlotOptions& options = {});

/// render_boxplot written to `png_path` as PNG. Throws as write_timeline_png.
SLFACE_API void write_boxplot_png(const std::vector<BoxGroup>& groups, const std::string& png_path,
                                  const BoxPlotOptions& options = {}, bool overwrite = false);

}  // namespace v1
}  // namespace slface
