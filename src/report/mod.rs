//! What a run leaves for people and for CI: Table 1, timings, figures, digests, golden files and
//! views of logged trees. Nothing
//! here recomputes a result; it formats what the stages produced (or what the log holds).

mod compare;
mod critical_path;
mod figure1;
mod figure2;
mod files;
mod golden;
mod handovers;
mod html;
mod markdown;
mod png;
mod run_dir;
mod shape;
mod svg;
mod table1;
mod tree_view;

pub use compare::{Column, Comparison, comparison_md};
pub use critical_path::{critical_path_md, stage_on};
pub use figure1::{Panel, figure1_svg};
pub use figure2::{PALETTE, Series, figure2_svg, parse_colour};
pub use files::{figure2_series, table_rows, write_atomic, write_atomic_bytes, write_figure, write_run_dir};
pub use golden::{golden_digests, golden_of, golden_summary};
pub use handovers::{Handed, handed_of_eval, handed_of_records, handovers_md};
pub use html::{ExplorerTree, Page, report_html};
pub use png::png_of;
pub use run_dir::{LOCK_FILE, RUN_FILES, RunDir, UNITS_DIR};
pub use shape::shape_targets;
pub use table1::{TableRow, learner_of, table1, timings_md};
pub use tree_view::{ActionView, CellView, LeafView, LoggedTree, MemberJ, NodeView, Selection};
