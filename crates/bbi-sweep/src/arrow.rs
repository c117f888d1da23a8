//! The contract's table schemas as Arrow schemas.

use std::sync::Arc;

use arrow_schema::{DataType, Field, Schema, SchemaRef};
use bbi_results::schema::{ColumnType, Table};

/// The Arrow schema of a results table.
pub trait ArrowSchema {
    /// Fields in column order, with the contract's names, types and nullability.
    fn schema(self) -> SchemaRef;
}

impl ArrowSchema for Table {
    fn schema(self) -> SchemaRef {
        let fields: Vec<Field> = self
            .columns()
            .iter()
            .map(|c| Field::new(c.name, data_type(c.ty), c.nullable))
            .collect();
        Arc::new(Schema::new(fields))
    }
}

/// The Arrow type of a column type.
pub fn data_type(ty: ColumnType) -> DataType {
    match ty {
        ColumnType::UInt64 => DataType::UInt64,
        ColumnType::Int64 => DataType::Int64,
        ColumnType::Float64 => DataType::Float64,
        ColumnType::Utf8 => DataType::Utf8,
        ColumnType::Boolean => DataType::Boolean,
    }
}
