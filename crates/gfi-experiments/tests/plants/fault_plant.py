#!/usr/bin/env python3
"""The toy plant with one fault, for gfi's protocol tests.

usage: fault_plant.py TOY_PLANT_PATH FAULT K

Behaves exactly like the toy plant (same hello, same answers) until it receives the K-th
trial, which it answers with FAULT: crash (exit 3 without answering), hang (never answer),
garbage (a line that is not JSON), wrong-id (the id plus one), nan (a NaN result, which
JSON cannot carry: the token NaN), null (a null result), long-line (2 MiB without a newline),
error (the plant's own failure, a valid answer). FAULT may also be bad-hello (protocol 99),
no-hello (exit at once) or silent-hello (never say hello).
"""
import importlib.util
import json
import sys
import time


def main():
    path, fault, k = sys.argv[1], sys.argv[2], int(sys.argv[3])
    spec = importlib.util.spec_from_file_location("toy_plant", path)
    toy = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(toy)
    if fault == "no-hello":
        sys.exit(2)
    if fault == "silent-hello":
        time.sleep(3600)
    hello = dict(toy.HELLO)
    if fault == "bad-hello":
        hello["protocol"] = 99
    print(json.dumps(hello), flush=True)
    trials = 0
    for line in sys.stdin:
        message = json.loads(line)
        if message.get("shutdown"):
            return
        trials += 1
        distance, effort = toy.throw(message["action"])
        reply = {"id": message["id"], "result": [distance], "effort": effort}
        if trials == k:
            if fault == "crash":
                sys.exit(3)
            if fault == "hang":
                time.sleep(3600)
            if fault == "garbage":
                print("the ball went over there", flush=True)
                continue
            if fault == "wrong-id":
                reply["id"] += 1
            if fault == "nan":
                reply["result"] = [float("nan")]
            if fault == "null":
                reply["result"] = [None]
            if fault == "long-line":
                sys.stdout.write("x" * (2 << 20))
                sys.stdout.flush()
                time.sleep(3600)
            if fault == "error":
                reply = {"id": message["id"], "error": "the camera lost the ball"}
        print(json.dumps(reply), flush=True)


if __name__ == "__main__":
    main()
