//! Prints the strict JSON Schema of the schedule wire format.
fn main() {
    print!("{}", point_schedule_dsl::schema::json_schema_string());
}
