//! Vehicle parameters: one table ([`table`]) of every value a ground station can read and
//! set, the live values ([`store`]; each gain's typed field in [`slot`]), the `--params` file ([`file`]) and the generated
//! reference ([`doc`]); from the same table the component metadata served over MAVLink FTP
//! ([`meta`]) and the packed `@PARAM/param.pck` ([`pck`]).

pub(crate) mod doc;
pub mod file;
pub(crate) mod meta;
pub(crate) mod pck;
pub(crate) mod slot;
pub(crate) mod store;
pub(crate) mod table;

pub use store::{Change, ParamError, ParamStore, Settings, StreamRates};
pub use table::{Binding, Kind, PARAMS, ParamDef, Setting};
