//! OpenAPI schemas for serde's internally tagged enums whose variants deny
//! unknown fields (`{"name": "gwo", "a_initial": 2}`).
//!
//! utoipa derives such an enum as `allOf: [$ref Params, {tag}]`, but the
//! referenced `Params` says `additionalProperties: false`, so no object
//! carrying the tag can validate. These helpers write each variant out as
//! one object: the tag, the variant's own properties, nothing else.
//!
//! utoipa also writes an inlined enum field with a doc comment or a
//! default as `allOf: [{enum…}, {description, default, type: object}]`,
//! which no string satisfies (the second part demands an object); the
//! variant's properties are folded back into one schema.
//!
//! In the document, [`name_variants`] then moves each variant to a
//! component of its own under a discriminator, so that client generators
//! name them (`NqsmaAlgorithm`, not `AlgorithmSpec1`).

use utoipa::openapi::schema::{
    AdditionalProperties, Discriminator, Object, ObjectBuilder, OneOf, Schema, SchemaType, Type,
};
use utoipa::openapi::{OpenApi, Ref, RefOr};
use utoipa::PartialSchema;

/// The variant `tag_field: tag` with the properties of `P`'s schema.
pub fn variant<P: PartialSchema>(tag_field: &str, tag: &str, description: &str) -> Object {
    let object = match P::schema() {
        RefOr::T(Schema::Object(object)) => object,
        _ => Object::with_type(Type::Object),
    };
    tagged(object, tag_field, tag, description)
}

/// `object` (its own properties) with the required tag added and every
/// other property refused.
pub fn tagged(mut object: Object, tag_field: &str, tag: &str, description: &str) -> Object {
    for property in object.properties.values_mut() {
        fold_field_notes(property);
    }
    let tag_schema = ObjectBuilder::new()
        .schema_type(Type::String)
        .enum_values(Some([tag]))
        .build();
    object
        .properties
        .insert(tag_field.to_string(), tag_schema.into());
    object.required.retain(|name| name != tag_field);
    object.required.insert(0, tag_field.to_string());
    object.additional_properties = Some(Box::new(AdditionalProperties::FreeForm(false)));
    object.description = Some(description.to_string());
    object
}

/// `allOf: [schema, notes]`, where `notes` only carries the field's
/// description and default, as one schema: the field's description first,
/// then the type's. Anything else is left as it is.
fn fold_field_notes(property: &mut RefOr<Schema>) {
    let RefOr::T(Schema::AllOf(all)) = property else {
        return;
    };
    let [RefOr::T(Schema::Object(schema)), RefOr::T(Schema::Object(notes))] = all.items.as_slice()
    else {
        return;
    };
    if !notes.properties.is_empty() || notes.enum_values.is_some() {
        return;
    }
    let mut folded = schema.clone();
    folded.default = notes.default.clone().or(folded.default);
    folded.description = match (&notes.description, &schema.description) {
        (Some(field), Some(kind)) => Some(format!("{field} {kind}")),
        (field, kind) => field.clone().or(kind.clone()),
    };
    *property = RefOr::T(Schema::Object(folded));
}

/// The schema of a string enum `T` as a field: `note` (the field's
/// description), then the type's, and `T::default()` as the default.
pub fn enum_field<T: PartialSchema + serde::Serialize + Default>(note: &str) -> RefOr<Schema> {
    let mut object = match T::schema() {
        RefOr::T(Schema::Object(object)) => object,
        _ => Object::with_type(Type::String),
    };
    object.default = serde_json::to_value(T::default()).ok();
    object.description = Some(match object.description.take() {
        Some(kind) => format!("{note} {kind}"),
        None => note.to_string(),
    });
    RefOr::T(Schema::Object(object))
}

/// One of `variants`, described as a whole by `description`.
pub fn one_of(variants: Vec<Object>, description: &str) -> RefOr<Schema> {
    let mut one_of = OneOf::new();
    one_of.items = variants.into_iter().map(Into::into).collect();
    one_of.description = Some(description.to_string());
    RefOr::T(Schema::OneOf(one_of))
}

/// Names the variants of the tagged `oneOf` component `schema`: each
/// variant whose `tag_field` is one string moves to the component
/// `{Tag}{suffix}` (`nqsma` and `Algorithm`: `NqsmaAlgorithm`), titled so,
/// and the `oneOf` refers to them under a discriminator on `tag_field`
/// with an explicit mapping. What a request may send is unchanged; client
/// generators get one named class per variant and dispatch on the tag.
pub fn name_variants(api: &mut OpenApi, schema: &str, tag_field: &str, suffix: &str) {
    let Some(components) = api.components.as_mut() else {
        return;
    };
    let Some(RefOr::T(Schema::OneOf(one_of))) = components.schemas.get_mut(schema) else {
        return;
    };
    let mut discriminator = Discriminator::new(tag_field);
    let mut named = Vec::new();
    for item in one_of.items.iter_mut() {
        let RefOr::T(Schema::Object(object)) = item else {
            continue;
        };
        let Some(tag) = tag_of(object, tag_field) else {
            continue;
        };
        let name = format!("{}{suffix}", pascal_case(&tag));
        object.title = Some(name.clone());
        let reference = format!("#/components/schemas/{name}");
        discriminator.mapping.insert(tag, reference.clone());
        named.push((name, std::mem::replace(item, Ref::new(reference).into())));
    }
    one_of.discriminator = Some(discriminator);
    // Every variant is an object; saying so on the union too keeps
    // validators that let the discriminator stand for the `oneOf` (Ajv,
    // in Redocly) from accepting a bare string, as `AlgorithmInput`'s
    // other branch is.
    one_of.schema_type = SchemaType::Type(Type::Object);
    components.schemas.extend(named);
}

/// The one value `object`'s `tag_field` may take.
fn tag_of(object: &Object, tag_field: &str) -> Option<String> {
    let RefOr::T(Schema::Object(tag)) = object.properties.get(tag_field)? else {
        return None;
    };
    match tag.enum_values.as_deref()? {
        [serde_json::Value::String(value)] => Some(value.clone()),
        _ => None,
    }
}

/// `per_whale` → `PerWhale`.
fn pascal_case(tag: &str) -> String {
    tag.split('_')
        .map(|word| {
            let mut chars = word.chars();
            chars
                .next()
                .map(|first| first.to_uppercase().chain(chars).collect::<String>())
                .unwrap_or_default()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::super::AlgorithmSpec;
    use serde_json::json;

    #[test]
    fn variant_fields_validate_as_their_json_strings() {
        let schema = serde_json::to_value(<AlgorithmSpec as utoipa::PartialSchema>::schema())
            .expect("schema");
        let validator = jsonschema::validator_for(&schema).expect("valid schema");
        for good in [
            json!({"name": "woa", "spiral_l": "reference", "random_whale": "per_dimension"}),
            json!({"name": "woa", "spiral_l": "paper", "random_whale": "per_whale"}),
            json!({"name": "gwo", "leader_update": "replace"}),
            json!({"name": "dbo", "group_split": "reference"}),
            json!({"name": "nqsma", "sel0_orbit": "per_coordinate"}),
        ] {
            assert!(validator.is_valid(&good), "{good}");
            serde_json::from_value::<AlgorithmSpec>(good).expect("parses");
        }
        for bad in [
            json!({"name": "woa", "spiral_l": "mirjalili"}),
            json!({"name": "gwo", "leader_update": {}}),
            json!({"name": "dbo", "group_split": 1}),
        ] {
            assert!(!validator.is_valid(&bad), "{bad}");
        }
        // One schema per field: the field's note, then the type's, and the
        // default.
        let woa = &schema["oneOf"][4]["properties"]["spiral_l"];
        assert_eq!(woa["type"], "string");
        assert_eq!(woa["default"], "paper");
        assert_eq!(woa["enum"], json!(["paper", "reference"]));
        let description = woa["description"].as_str().expect("description");
        assert!(description.starts_with("Spiral parameter l. How"));
        assert!(description.contains("WOA.m"), "{description}");
    }
}
