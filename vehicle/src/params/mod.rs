//! Vehicle parameters: one table ([`table`]) of every value a ground station can read and
//! set, the live values ([`store`]; each gain's typed field in [`slot`]), the `--params` file ([`file`]) and the generated
//! reference ([`doc`]); from the same table the component metadata served over MAVLink FTP
//! ([`meta`]) and the packed `@PARAM/param.pck` ([`pck`]).

pub mod doc;
pub mod file;
pub mod meta;
pub mod pck;
pub mod slot;
pub mod store;
pub mod table;

pub use store::{Change, ParamError, ParamStore, Settings, StreamRates};
pub use table::{Binding, Kind, PARAMS, ParamDef, Setting};
