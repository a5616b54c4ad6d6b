# An independent reader of fluentpick's MCAP export: the PyPI `mcap` package reads the file,
# `jsonschema` checks every JSON message against its channel's schema. Writes the LCM messages
# in file order as JSON lines to argv[2] and prints a summary of the scene topics.
import base64
import json
import sys

from jsonschema import Draft202012Validator
from mcap.reader import make_reader

path, lines_path = sys.argv[1], sys.argv[2]
validators = {}
summary = {"topics": {}, "invalid": 0, "first_invalid": None, "tf_children": {},
           "frame_ids": {}, "field_entities": {}, "fields": [], "longest_path": {}}
with open(path, "rb") as f, open(lines_path, "w") as out:
    reader = make_reader(f)
    header = reader.get_header()
    summary["library"] = header.library
    for schema, channel, message in reader.iter_messages(log_time_order=False):
        t = summary["topics"].setdefault(channel.topic, {
            "count": 0, "encoding": channel.message_encoding,
            "schema": schema.name if schema else None,
            "schema_encoding": schema.encoding if schema else None, "lcm_type": None})
        t["count"] += 1
        if channel.message_encoding == "lcm":
            out.write(json.dumps({"topic": channel.topic, "log_time": message.log_time,
                                  "raw": base64.b64encode(message.data).decode()}) + "\n")
            continue
        value = json.loads(message.data)
        if schema.id not in validators:
            validators[schema.id] = Draft202012Validator(json.loads(schema.data))
        err = next(iter(validators[schema.id].iter_errors(value)), None)
        if err is not None:
            summary["invalid"] += 1
            if summary["first_invalid"] is None:
                summary["first_invalid"] = f"{channel.topic} at {message.log_time}: {err.message}"
        lcm_type = channel.metadata.get("lcm_type")
        if lcm_type is not None:
            t["lcm_type"] = lcm_type
            out.write(json.dumps({"topic": channel.topic, "log_time": message.log_time,
                                  "publish_time": message.publish_time, "type": lcm_type,
                                  "message": value}) + "\n")
            continue
        if schema.name == "foxglove.FrameTransform":
            c = summary["tf_children"]
            c[value["child_frame_id"]] = c.get(value["child_frame_id"], 0) + 1
        elif schema.name == "foxglove.SceneUpdate":
            if channel.topic == "/scene/field":
                summary["fields"].append({"log_time": message.log_time, "points": {
                    e["frame_id"]: len(e["lines"][0]["points"]) if e["lines"] else 0
                    for e in value["entities"]}})
            for e in value["entities"]:
                ids = summary["frame_ids"].setdefault(channel.topic, [])
                if e["frame_id"] not in ids:
                    ids.append(e["frame_id"])
                if channel.topic == "/scene/field":
                    summary["field_entities"][e["id"]] = {
                        "frame_id": e["frame_id"], "arrows": len(e["arrows"]),
                        "points": len(e["lines"][0]["points"]) if e["lines"] else 0}
        elif schema.name == "foxglove.PosesInFrame":
            n = summary["longest_path"].get(channel.topic, 0)
            summary["longest_path"][channel.topic] = max(n, len(value["poses"]))
print(json.dumps(summary))
